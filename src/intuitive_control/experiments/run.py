"""The controller of a spec, and runs of a scenario: that controller against its simulated
plant."""

from __future__ import annotations

import time
from dataclasses import dataclass

from ..config.scenario import Scenario
from ..config.spec import ControllerSpec
from ..method.controller import HybridController
from ..sim.simulate import SimulationResult, simulate

__all__ = ["RunResult", "build_controller", "run_scenario"]


def build_controller(spec: ControllerSpec) -> HybridController:
    """The controller of a spec, given only what the spec's case allows it to know.

    Parameters
    ----------
    spec : ControllerSpec
        What the controller is told: ``scenario.spec``, or
        :func:`~intuitive_control.config.load_spec` of a file without a plant. It holds no
        plant, so the controller cannot reach one.

    Returns
    -------
    HybridController
        A controller in its first stage (``stabilize``), ready for ``step(t, x)``.

    Raises
    ------
    TypeError
        For anything but a :class:`ControllerSpec` (a whole scenario, a plant, ...).

    Notes
    -----
    ``known-b`` passes ``B``; ``unknown-ab`` and ``lipschitz`` pass neither ``A`` nor ``B``
    (``lipschitz`` has ``alpha`` in its reference model); ``rigid-body`` passes ``A = 0``. The
    input limits and the reference input of the spec are passed on.
    """
    if not isinstance(spec, ControllerSpec):
        raise TypeError(
            f"build_controller takes a ControllerSpec (e.g. scenario.spec), got "
            f"{type(spec).__name__}"
        )
    return HybridController(
        reference=spec.reference,
        weights=spec.weights,
        settings=spec.settings,
        B=spec.known_B,
        sign_L=spec.sign_L,
        known_A=spec.known_A,
        reference_input=spec.reference_input,
        input_limits=spec.input_limits,
    )


@dataclass
class RunResult:
    """A finished scenario run.

    Parameters
    ----------
    scenario : Scenario
        What was run.
    controller : HybridController
        The controller after the run (stage log, phases, identification).
    simulation : SimulationResult
        The sampled time series.
    wall_seconds : float
        Wall-clock time of the simulation.
    """

    scenario: Scenario
    controller: HybridController
    simulation: SimulationResult
    wall_seconds: float


def run_scenario(scenario: Scenario, *, stop=None, gains: bool = True) -> RunResult:
    """Simulate a scenario's plant under the controller of its spec.

    Parameters
    ----------
    scenario : Scenario
        The scenario to simulate.
    stop : callable, optional
        ``stop(controller) -> bool``, asked after every sample, ends the run early when it
        returns ``True`` (a benchmark's wall-time budget); the result then holds the run so far.
    gains : bool
        Record the controller's gain at every sample (the simulation's ``K``); ``False``
        leaves it out (:func:`~intuitive_control.sim.simulate.simulate`).

    Raises
    ------
    ConfigError
        When the scenario has no simulated plant (a controller spec for a real plant).
    """
    sim = scenario.require_simulation()
    controller = build_controller(scenario.spec)
    start = time.perf_counter()
    result = simulate(
        sim.plant,
        controller,
        sim.x0,
        t_final=sim.t_final,
        t_max=sim.t_max if sim.t_max is not None else controller.time_scale.run_length,
        settle_time=sim.settle_time,
        substeps=sim.substeps,
        measure=None if sim.measure is None else sim.measure(),
        stop=stop,
        disturbance=sim.disturbance,
        changes=sim.changes,
        gains=gains,
    )
    return RunResult(scenario, controller, result, time.perf_counter() - start)
