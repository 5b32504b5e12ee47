"""Runs of a scenario: the controller it allows, simulated against its plant."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..config.scenario import Scenario
from ..method.controller import HybridController
from ..sim.simulate import SimulationResult, simulate

__all__ = ["RunResult", "build_controller", "run_scenario"]


def build_controller(scenario: Scenario) -> HybridController:
    """The controller of a scenario, given only what its case allows it to know.

    Parameters
    ----------
    scenario : Scenario
        The scenario whose controller to build.

    Notes
    -----
    ``known-b`` passes ``B``; ``unknown-ab`` and ``lipschitz`` pass neither ``A`` nor ``B``
    (``lipschitz`` has ``alpha`` in its reference model); ``rigid-body`` passes ``A = 0``.
    """
    known_B = scenario.truth.B if scenario.case == "known-b" else None
    known_A = np.zeros((3, 3)) if scenario.case == "rigid-body" else None
    return HybridController(
        reference=scenario.reference,
        weights=scenario.weights,
        settings=scenario.settings,
        B=known_B,
        sign_L=scenario.sign_L,
        known_A=known_A,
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


def run_scenario(scenario: Scenario) -> RunResult:
    """Simulate a scenario's plant under its controller.

    Parameters
    ----------
    scenario : Scenario
        The scenario to simulate.
    """
    controller = build_controller(scenario)
    start = time.perf_counter()
    sim = simulate(
        scenario.plant,
        controller,
        scenario.x0,
        t_final=scenario.t_final,
        t_max=scenario.t_max,
        settle_time=scenario.settle_time,
        substeps=scenario.substeps,
        measure=None if scenario.measure is None else scenario.measure(),
    )
    return RunResult(scenario, controller, sim, time.perf_counter() - start)
