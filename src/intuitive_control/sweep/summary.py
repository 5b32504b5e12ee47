"""Statistics of a sweep: the Table 8.1 analog per setting, as JSON-ready data and Markdown.

The truth the learned numbers are compared with comes from
:mod:`intuitive_control.evaluation.truth`: ``P*`` of each phase's weights for the true plant,
with the ``alpha`` the scenario's controller is told, ``K* = R^-1 B' P*``, and "stabilizes"
meaning that ``A + alpha I - B K`` is Hurwitz.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from ..evaluation.truth import scenario_true_P, stabilizes, true_gain
from ..experiments.record import plain
from .plan import scenario_data
from .spec import SweepSpec

#: Outcomes of a run, as ``result_to_dict`` reports them.
OUTCOMES = ("identified", "unverified", "incomplete", "failed")

__all__ = ["phase_entry", "stabilizing", "summarize", "summary_markdown", "write_summary_json"]


def phase_entry(record: dict, index: int) -> dict | None:
    """The entry of phase ``index`` (1-based) of a run's ``optimize`` list, or ``None``.

    Parameters
    ----------
    record : dict
        A run record.
    index : int
        Phase number.
    """
    result = record.get("result") or {}
    for p in result.get("optimize", []):
        if p["phase"] == index:
            return p
    return None


def stabilizing(truth: dict, K) -> bool:
    """Whether a learned gain stabilizes the true plant of :func:`summarize`'s ``truth``.

    Parameters
    ----------
    truth : dict
        ``summary["truth"]`` (its ``A``, ``B`` and ``alpha``).
    K : array_like
        A learned gain.
    """
    return stabilizes(truth["A"], truth["B"], K, alpha=truth["alpha"])


def _stats(arrays: list) -> tuple[list | None, list | None]:
    if not arrays:
        return None, None
    A = np.array(arrays, dtype=float)
    mean = A.mean(axis=0)
    std = A.std(axis=0, ddof=1) if len(arrays) > 1 else np.full(mean.shape, np.nan)
    return mean.tolist(), std.tolist()


def _truth(spec: SweepSpec) -> dict:
    from ..config.scenario import parse_scenario

    scenario = parse_scenario(scenario_data(spec, 0, 0), source=spec.base_source)
    truth = scenario.simulation.truth
    B = truth.B
    out = {
        "A": truth.A.tolist(),
        "B": B.tolist(),
        "alpha": scenario.spec.reference.alpha,
        "phases": [],
    }
    for w in scenario.spec.weights:
        P = scenario_true_P(scenario, w.Q, w.R)
        out["phases"].append(
            {
                "Q": w.Q.tolist(),
                "R": w.R.tolist(),
                "P": None if P is None else P.tolist(),
                "K": None if P is None else true_gain(B, w.R, P).tolist(),
            }
        )
    return out


def summarize(spec: SweepSpec, records: Iterable[dict]) -> dict:
    """The Table 8.1 analog: statistics of the learned quantities per setting.

    For every setting: ``N``, ``Ts``, ``runs`` (planned), ``completed`` (runs whose first phase
    finished), ``stabilizing`` (of those, learned gains that stabilize the true plant),
    ``errors``, ``K_mean``, ``K_std``, ``P_mean``, ``P_std`` (phase 1, over the stabilizing
    gains; sample standard deviation, ``ddof=1``), ``K_mean_all`` ... ``P_std_all`` (over every
    completed run), ``K_bias_relative`` and ``K_std_relative`` (mean error and spread relative
    to the truth, elementwise where the truth is nonzero; also for ``P``), the same for phase 2
    (``K2_*``, ``P2_*``), ``identified`` with ``A_mean``, ``A_std``, ``B_mean``, ``B_std``
    (every run that reached identification), and ``outcomes`` (runs per outcome of the
    controller: identified, unverified, incomplete, failed).

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    records : iterable of dict
        Run records (:func:`~intuitive_control.sweep.execute.run_task`,
        :func:`~intuitive_control.sweep.store.read_records`).

    Returns
    -------
    dict
        ``sweep`` (the spec), ``truth`` (true ``A``, ``B``, ``alpha`` and per phase ``Q``,
        ``R``, ``P``, ``K``) and ``settings`` (one entry per setting, as above), JSON-ready.
    """
    records = list(records)
    truth = _truth(spec)
    settings = []
    for index, setting in enumerate(spec.settings):
        rs = [r for r in records if r["setting_index"] == index]
        ok = [r for r in rs if r["status"] == "ok"]
        entry = {
            "label": setting.label,
            "N": setting.N,
            "Ts": setting.Ts,
            "runs": spec.runs,
            "recorded": len(rs),
            "errors": sum(r["status"] != "ok" for r in rs),
        }
        for phase, suffix in ((1, ""), (2, "2")):
            ps = [p for p in (phase_entry(r, phase) for r in ok) if p is not None]
            # Noisy data can send the iteration to the anti-stabilizing solution of the
            # Riccati equation (a gain that destabilizes the rig, K11 < 0 here): such runs are
            # counted and kept apart; the statistics are over the stabilizing gains, and over
            # all completed runs under the ``_all`` keys.
            good = [p for p in ps if stabilizing(truth, p["K"])]
            entry[f"completed{suffix}"] = len(ps)
            entry[f"stabilizing{suffix}"] = len(good)
            for key in ("K", "P"):
                mean, std = _stats([p[key] for p in good])
                entry[f"{key}{suffix}_mean"], entry[f"{key}{suffix}_std"] = mean, std
                mean_all, std_all = _stats([p[key] for p in ps])
                entry[f"{key}{suffix}_mean_all"], entry[f"{key}{suffix}_std_all"] = (
                    mean_all,
                    std_all,
                )
                if mean is not None and phase <= len(truth["phases"]):
                    true = truth["phases"][phase - 1][key]
                    if true is None:
                        continue
                    true = np.array(true)
                    with np.errstate(divide="ignore", invalid="ignore"):
                        rel = np.where(true != 0, (np.array(mean) - true) / np.abs(true), np.nan)
                        spread = np.where(true != 0, np.array(std) / np.abs(true), np.nan)
                    entry[f"{key}{suffix}_bias_relative"] = rel.tolist()
                    entry[f"{key}{suffix}_std_relative"] = spread.tolist()
        entry["outcomes"] = {o: sum(r["result"].get("outcome") == o for r in ok) for o in OUTCOMES}
        idents = [r["result"]["identified"] for r in ok if "identified" in r["result"]]
        entry["identified"] = len(idents)
        for key in ("A", "B"):
            mean, std = _stats([i[key] for i in idents])
            entry[f"{key}_mean"], entry[f"{key}_std"] = mean, std
        entry["restarts"] = sum(  # returns to stabilizing; notes inside a stage do not count
            max(
                0,
                sum(s["changed"] and s["stage"] == "stabilize" for s in r["result"]["stages"]) - 1,
            )
            for r in ok
        )
        settings.append(entry)
    return plain(
        {
            "sweep": {
                "name": spec.name,
                "description": spec.description,
                "scenario": spec.base_source,
                "runs": spec.runs,
                "seed": spec.seed,
                "randomize": list(spec.randomize),
                "source": spec.source,
            },
            "truth": truth,
            "settings": settings,
        }
    )


def _fmt(item, digits: int = 4) -> str:
    if item is None:
        return "-"
    arr = np.asarray(item, dtype=float)
    if arr.ndim == 0:
        return "-" if not np.isfinite(arr) else f"{float(arr):.{digits}g}"
    if arr.ndim == 2 and arr.shape[0] == 1:
        arr = arr[0]
    if arr.ndim == 1:
        return "[" + ", ".join(_fmt(v, digits) for v in arr) + "]"
    return "[" + "; ".join(", ".join(_fmt(v, digits) for v in row) for row in arr) + "]"


def summary_markdown(summary: dict) -> str:
    """The summary as Markdown: Table 8.1 (phase 1), phase 2, and the identification.

    Parameters
    ----------
    summary : dict
        Output of :func:`summarize`.
    """
    t = summary["truth"]
    lines = [
        f"## {summary['sweep']['name']}: phase 1 (Table 8.1 analog)",
        "",
        f"True K_lqr1 = {_fmt(t['phases'][0]['K'])}, P_lqr1 = {_fmt(t['phases'][0]['P'])}. "
        "runs: phase finished / planned; E, sigma: mean and sample standard deviation over "
        "the learned gains that stabilize the true plant.",
        "",
        "| setting | N | Ts [s] | runs | stabilizing | E(K) | sigma(K) | E(P) | sigma(P) |",
        "| --- | ---: | ---: | ---: | ---: | --- | --- | --- | --- |",
    ]
    for s in summary["settings"]:
        lines.append(
            f"| {s['label']} | {s['N']} | {s['Ts']:g} | {s['completed']}/{s['runs']} "
            f"| {s['stabilizing']} | {_fmt(s['K_mean'])} | {_fmt(s['K_std'])} "
            f"| {_fmt(s['P_mean'])} | {_fmt(s['P_std'])} |"
        )
    if len(t["phases"]) > 1:
        lines += [
            "",
            f"Phase 2: true K_lqr2 = {_fmt(t['phases'][1]['K'])}, "
            f"P_lqr2 = {_fmt(t['phases'][1]['P'])}",
            "",
            "| setting | runs | stabilizing | E(K2) | sigma(K2) | E(P2) | sigma(P2) |",
            "| --- | ---: | ---: | --- | --- | --- | --- |",
        ]
        for s in summary["settings"]:
            lines.append(
                f"| {s['label']} | {s['completed2']}/{s['runs']} | {s['stabilizing2']} | "
                f"{_fmt(s['K2_mean'])} | {_fmt(s['K2_std'])} | {_fmt(s['P2_mean'])} | "
                f"{_fmt(s['P2_std'])} |"
            )
    lines += [
        "",
        f"Identification: true A = {_fmt(t['A'])}, B = {_fmt(t['B'])}",
        "",
        "| setting | identified | E(A) | sigma(A) | E(B) | sigma(B) | restarts |",
        "| --- | ---: | --- | --- | --- | --- | ---: |",
    ]
    for s in summary["settings"]:
        lines.append(
            f"| {s['label']} | {s['identified']}/{s['runs']} | {_fmt(s['A_mean'])} | "
            f"{_fmt(s['A_std'])} | {_fmt(s['B_mean'])} | {_fmt(s['B_std'])} | "
            f"{s['restarts']} |"
        )
    lines += [
        "",
        "Outcomes of the controller (runs per setting):",
        "",
        "| setting | " + " | ".join(OUTCOMES) + " |",
        "| --- | " + " | ".join("---:" for _ in OUTCOMES) + " |",
    ]
    for s in summary["settings"]:
        lines.append(
            f"| {s['label']} | " + " | ".join(str(s["outcomes"][o]) for o in OUTCOMES) + " |"
        )
    return "\n".join(lines) + "\n"


def write_summary_json(summary: dict, path) -> Path:
    """Write :func:`summarize`'s output as JSON.

    Parameters
    ----------
    summary : dict
        Output of :func:`summarize`.
    path : path-like
        File to write (parent directories are created).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    return path
