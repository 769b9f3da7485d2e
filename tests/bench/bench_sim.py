"""Speed of a simulated trial with the C core in the loop (printed, never asserted).

Targets (issue 4): a 3 s multilink trial <= 30 ms on one core (>= 100x real time), a simplified
trial <= 10 ms (>= 300x). Run by `make bench` (tests/bench/run_all.py) or on its own.

Beside them (issue 11), the same chain stepped by MuJoCo from Python with the core in the loop (the
`xcheck` extra): the paper's masses, lengths and joint impedances and the thigh's slide, implicitfast at the loop's
0.2 ms step, the foot pinned to the wall by a connect constraint (MuJoCo has no paper contact law),
rotor thrusts applied as body forces, the core stepped every 10 ms on MuJoCo's accelerometer and
gyro; the ratio to our C loop is measured in the same run.
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from sim_harness.trial.config import wall_core  # noqa: E402
from sim_harness.trial.run import TrialConfig, run_trial  # noqa: E402


def _best_ms(cfg: TrialConfig, record: bool, n: int) -> float:
    run_trial(cfg, record=record)  # warm-up (builds/loads the extension)
    best = float("inf")
    for _ in range(n):
        # CPU time of this process: the machine is shared, wall time counts the neighbours too.
        t0 = time.process_time()
        run_trial(cfg, record=record)
        best = min(best, time.process_time() - t0)
    return best * 1e3


def _mujoco_chain_xml(pv, dt_s: float) -> str:
    links, close = "", ""
    for k in range(4):
        pos = f"{pv.mountX} 0 {pv.mountZ}" if k == 0 else f"{pv.l[k - 1]} 0 0"
        i = pv.inertia[k + 1]
        # The thigh's slide after j1's hinge, as multilink.py has it (test_xcheck_mujoco.py checks the terms).
        slide = (f'<joint name="e" type="slide" axis="1 0 0" stiffness="{pv.kThigh}" damping="{pv.bThigh}"/>'
                 if k == 0 else "")
        links += (f'<body name="l{k + 1}" pos="{pos}"><joint name="a{k + 1}" type="hinge" axis="0 -1 0" '
                  f'stiffness="{pv.k[k]}" damping="{pv.b[k]}"/>{slide}'
                  f'<inertial pos="{0.5 * pv.l[k]} 0 0" mass="{pv.m[k + 1]}" diaginertia="{i} {i} {i}"/>')
        close += "</body>"
    foot = f'<site name="foot" pos="{pv.l[3]} 0 0"/>'
    i0 = pv.inertia[0]
    return f"""
<mujoco>
  <option gravity="0 0 {-pv.g}" integrator="implicitfast" timestep="{dt_s}"/>
  <worldbody>
    <body name="body" pos="0 0 0">
      <joint name="x" type="slide" axis="1 0 0"/><joint name="z" type="slide" axis="0 0 1"/>
      <joint name="phi" type="hinge" axis="0 -1 0"/>
      <inertial pos="0 0 0" mass="{pv.m[0]}" diaginertia="{i0} {i0} {i0}"/>
      <site name="imu"/>
      {links}{foot}{close}
    </body>
  </worldbody>
  <equality><connect site1="foot" site2="anchor"/></equality>
  <worldbody><site name="anchor" pos="{pv.mountX + pv.l.sum()} 0 0"/></worldbody>
  <sensor><accelerometer site="imu"/><gyro site="imu"/></sensor>
</mujoco>"""


def _mujoco_trial_ms(duration_s: float, n: int) -> float | None:
    """CPU ms of the MuJoCo chain with the core in the loop (best of n), or None without mujoco."""
    try:
        import mujoco
    except ImportError:
        return None
    import math

    import numpy as np

    from sim_harness.core.binding import Core
    from sim_harness.plants import multilink as ml
    from sim_harness.plants.airframe import crazyflie42_airframe
    from sim_harness.trial.loop import DT_COARSE_S

    pv = ml.P(ml.pack_params(crazyflie42_airframe(), 0.0))
    model = mujoco.MjModel.from_xml_string(_mujoco_chain_xml(pv, DT_COARSE_S))
    steps_per_tick = int(round(0.01 / DT_COARSE_S))
    best = float("inf")
    for _ in range(n):
        data = mujoco.MjData(model)
        data.qpos[2] = -math.radians(30.0)
        mujoco.mj_forward(model, data)
        # Pin the foot where it is at the start (the held foot at the catch).
        model.site_pos[model.site("anchor").id] = data.site_xpos[model.site("foot").id]
        mujoco.mj_forward(model, data)
        core = Core()
        body = model.body("body").id
        t0 = time.process_time()
        motors = np.zeros(4)
        for tick in range(int(round(duration_s * 100))):
            acc = data.sensordata[0:3] / pv.g
            gyro = np.degrees(data.sensordata[3:6])
            out = core.step(acc, gyro, 0.0, math.degrees(data.qpos[2]), tick, "start" if tick == 0 else "none")
            motors[:] = out.motor if out.mode == "motors" else 0.0
            f = 0.12 * motors  # per-rotor thrust [N], linear map
            phi = data.qpos[2]
            zb = np.array([-math.sin(phi), 0.0, math.cos(phi)])
            torque_y = pv.rotorX * ((f[1] + f[2]) - (f[0] + f[3]))  # about +y (MuJoCo), nose down positive
            data.xfrc_applied[body, 0:3] = (f.sum()) * zb
            data.xfrc_applied[body, 4] = torque_y
            for _ in range(steps_per_tick):
                mujoco.mj_step(model, data)
        best = min(best, time.process_time() - t0)
    return best * 1e3


def main() -> int:
    rows = [
        ("multilink 3 s, flip-and-flap, 2 m/s, vertical (record=False)",
         TrialConfig(model="multilink", duration_s=3.0), False, 30.0),
        ("multilink 3 s, stiffer flap (full scale 1 N, kd 3)",
         TrialConfig(model="multilink", duration_s=3.0, core=replace(wall_core(0.0), pdFullScale_N=1.0, kd=3.0)), False, 30.0),
        ("multilink 3 s, -30 deg wall (record=False)",
         TrialConfig(model="multilink", wall_alpha_deg=-30.0, duration_s=3.0), False, 30.0),
        ("multilink 3 s with the FlightLog (record=True)",
         TrialConfig(model="multilink", duration_s=3.0), True, None),
        ("simplified 3 s, flip-and-flap, 1 m/s (record=False)",
         TrialConfig(model="simplified", v0_mps=1.0), False, 10.0),
    ]
    ours = None
    for label, cfg, record, target in rows:
        ms = _best_ms(cfg, record, 7)
        ours = ms if ours is None else ours
        rt = cfg.duration_s * 1e3 / ms
        tgt = f"  (target <= {target:g} ms: {'met' if ms <= target else 'NOT met'})" if target else ""
        print(f"{label}: {ms:.1f} ms CPU, {rt:.0f}x real time{tgt}", flush=True)
    mj = _mujoco_trial_ms(3.0, 3)
    if mj is None:
        print("MuJoCo chain: skipped (pip install -e '.[xcheck]' for mujoco)")
    else:
        print(f"MuJoCo chain 3 s, 0.2 ms implicitfast steps, core from Python every 10 ms: {mj:.1f} ms CPU, "
              f"{3000.0 / mj:.0f}x real time; {mj / ours:.1f}x the C loop's first row, same run", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
