"""A cheap deterministic stand-in for sim_harness.trial.run.run_trial, for the runner's tests.

It perches below a speed limit that depends on the strategy, the wall, the gains and the
adhesion, with a seeded jitter, so results depend on every input the sweep controls.
"""

from __future__ import annotations

import math
import os
import signal

import numpy as np

from sim_harness.studies.sweep import SweepPlan
from sim_harness.studies.grid import SweepGrid, grid_points
from sim_harness.studies.scatter import Nominal, Scatter
from sim_harness.studies.specs import TrialOutcome, TrialSpec, make_spec


NOMINAL = Nominal(impact_pitch_deg=30.0, adhesion_N=1.0, motor_tau_up_s=0.0125, motor_tau_down_s=0.025, duration_s=3.0)
CALLS: list[tuple[int, int]] = []


def limit_mps(spec: TrialSpec) -> float:
    p = spec.point
    base = 1.5 if p.strategy == "flip" else 3.0 - 0.5 * math.log(p.kd / 1.5) ** 2 - 20.0 * (p.kp - 0.1) ** 2
    return base + 0.01 * p.wall_alpha_deg + 0.5 * (spec.adhesion_N - 1.0)


def fake_trial(spec: TrialSpec) -> TrialOutcome:
    CALLS.append((spec.point.index, spec.trial_index))
    jitter = float(np.random.default_rng(spec.seed).uniform(-0.1, 0.1))
    over = spec.v0_mps + jitter - limit_mps(spec)
    if over <= 0:
        return TrialOutcome("perched", "settled", {"time_to_perch_s": 1.0 + jitter})
    if over <= 0.5:
        return TrialOutcome("detached", "demand above adhesion", {"detach_t_s": 0.3})
    return TrialOutcome("bounced", "foot never held", {})


def interrupting_trial(spec: TrialSpec) -> TrialOutcome:
    """Ctrl-C arrives during point 2 (inline: raised here; in a worker: SIGINT to the parent)."""
    if spec.point.index == 2 and spec.trial_index == 1:
        if os.getpid() == MAIN_PID:
            raise KeyboardInterrupt
        os.kill(os.getppid(), signal.SIGINT)
    return fake_trial(spec)


def killing_trial(spec: TrialSpec) -> TrialOutcome:
    """A worker is killed (as by the OOM killer) at point 3."""
    if spec.point.index == 3 and spec.trial_index == 0:
        os.kill(os.getpid(), signal.SIGKILL)
    return fake_trial(spec)


def failing_trial(spec: TrialSpec) -> TrialOutcome:
    if spec.point.index == 1:
        raise RuntimeError("integrator blew up")
    return fake_trial(spec)


MAIN_PID = os.getpid()


def small_plan(trials: int = 4, seed: int = 7, **grid: object) -> SweepPlan:
    axes = dict(speeds_mps=(1.0, 2.0, 3.0), wall_angles_deg=(0.0, -30.0))
    axes.update(grid)  # type: ignore[arg-type]
    return SweepPlan(SweepGrid(**axes), trials=trials, seed=seed, model="multilink", nominal=NOMINAL)


def test_that_the_double_is_a_deterministic_function_of_the_spec() -> None:


    point = grid_points(small_plan().grid, "multilink")[4]
    a = make_spec(point, 3, 7, Scatter(), NOMINAL)
    b = make_spec(point, 3, 7, Scatter(), NOMINAL)
    assert fake_trial(a) == fake_trial(b)
