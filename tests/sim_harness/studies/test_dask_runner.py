"""Sweeps and tunes on a Dask cluster: 2 worker processes on loopback, the same rows as the local pool."""

from __future__ import annotations

import json
import os
import signal
import sys
import time
from pathlib import Path
from typing import Iterator

import pytest

pytest.importorskip("distributed", reason="Dask is not installed (pip install 'flipflap[dask]')")

from distributed import LocalCluster  # noqa: E402

from host_tools.errors import UsageError  # noqa: E402
from sim_harness.studies import dask_runner, sweep  # noqa: E402
from sim_harness.studies.grid import SweepGrid  # noqa: E402
from sim_harness.studies.runner import open_runner  # noqa: E402
from sim_harness.studies.specs import TrialOutcome, TrialSpec  # noqa: E402
from sim_harness.studies.sweep import SweepPlan, run_sweep  # noqa: E402
from sim_harness.studies.table import read_trials  # noqa: E402
from sim_harness.studies.tune import TunePlan, TuneSpace, tune  # noqa: E402
from test_sweep_double import NOMINAL, fake_trial, small_plan  # noqa: E402

TIMING = ("jobs", "elapsed_s", "trials_per_s")


@pytest.fixture(scope="module")
def scheduler() -> Iterator[str]:
    """The address of a running 2-worker scheduler on loopback, as a user's cluster would be."""
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address="127.0.0.1:0")
    try:
        yield cluster.scheduler_address
    finally:
        cluster.close()


def _key(row: dict) -> tuple[int, int]:
    return (row["point_index"], row["trial_index"])


def _canon(rows: list[dict]) -> list[str]:
    """Rows as comparable text, order aside (NaN metrics compare equal as text)."""
    return sorted(json.dumps(r, sort_keys=True) for r in rows)


def _summary(folder: Path) -> dict:
    s = json.loads((folder / sweep.SUMMARY_JSON).read_text())
    for k in TIMING:
        s.pop(k)
    return s


def killing_once_trial(spec: TrialSpec) -> TrialOutcome:
    """The first worker to reach point 3 dies there (as by the OOM killer); its rerun lives."""
    marker = Path(os.environ["FLIPFLAP_TEST_KILL_MARKER"])
    if spec.point.index == 3 and spec.trial_index == 0:
        try:
            marker.touch(exist_ok=False)
        except FileExistsError:
            pass
        else:
            os.kill(os.getpid(), signal.SIGKILL)
    return fake_trial(spec)


def client_interrupting_trial(spec: TrialSpec) -> TrialOutcome:
    """Ctrl-C reaches the client (not the worker) while point 10 runs."""
    if spec.point.index == 10 and spec.trial_index == 0:
        os.kill(int(os.environ["FLIPFLAP_TEST_CLIENT_PID"]), signal.SIGINT)
        time.sleep(0.5)
    return fake_trial(spec)


def test_that_a_sweep_on_a_cluster_equals_the_local_run_row_for_row(tmp_path: Path, scheduler: str) -> None:
    plan = small_plan(trials=5)
    run_sweep(plan, tmp_path / "local", jobs=2, trial_fn=fake_trial, progress=False)
    res = run_sweep(plan, tmp_path / "dask", trial_fn=fake_trial, progress=False, scheduler=scheduler)
    assert res.complete and res.jobs == 2
    local = (tmp_path / "local" / sweep.TRIALS_CSV).read_text().splitlines()
    dask = (tmp_path / "dask" / sweep.TRIALS_CSV).read_text().splitlines()
    assert len(local) == 1 + 5 * 12 and dask[0] == local[0] and sorted(dask) == sorted(local)
    assert _summary(tmp_path / "dask") == _summary(tmp_path / "local")


def test_that_the_progress_line_names_the_workers(tmp_path: Path, scheduler: str,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    run_sweep(small_plan(trials=2), None, trial_fn=fake_trial, progress=True, scheduler=scheduler)
    err = capsys.readouterr().err
    assert "24/24" in err and f"on 2 workers at {scheduler}" in err


def test_that_killing_a_worker_mid_sweep_still_completes_with_every_trial_once(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    marker = tmp_path / "killed"
    monkeypatch.setenv("FLIPFLAP_TEST_KILL_MARKER", str(marker))  # before the workers start
    plan = small_plan(trials=4)
    res = run_sweep(plan, tmp_path / "out", trial_fn=killing_once_trial, progress=False, scheduler="local:2")
    assert marker.exists(), "no worker was killed: the test proved nothing"
    assert res.complete
    keys = [_key(r) for r in read_trials(tmp_path / "out" / sweep.TRIALS_CSV)]
    assert sorted(keys) == [(p, t) for p in range(12) for t in range(4)]
    ref = run_sweep(plan, None, jobs=1, trial_fn=fake_trial, progress=False)
    assert _canon(res.rows) == _canon(ref.rows)


def test_that_ctrl_c_of_the_client_keeps_what_finished_and_a_rerun_resumes(
        tmp_path: Path, scheduler: str, monkeypatch: pytest.MonkeyPatch, ctrl_c: None) -> None:
    monkeypatch.setenv("FLIPFLAP_TEST_CLIENT_PID", str(os.getpid()))
    # The running cluster's workers started before the variable was set: start a cluster that has it.
    # 120 trials in chunks of 10, 8 in flight: point 10 goes out only after 3 chunks came back.
    plan = small_plan(trials=10)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(plan, tmp_path, trial_fn=client_interrupting_trial, progress=False, scheduler="local:2")
    kept = read_trials(tmp_path / sweep.TRIALS_CSV)
    assert 30 <= len(kept) < 120
    done = run_sweep(plan, tmp_path, trial_fn=fake_trial, progress=False, scheduler=scheduler)
    assert done.complete and done.resumed_trials == len(kept) and done.new_trials == 120 - len(kept)
    ref = run_sweep(plan, None, jobs=1, trial_fn=fake_trial, progress=False)
    assert _canon(done.rows) == _canon(ref.rows)


def test_that_a_tune_on_a_cluster_finds_what_the_local_pool_finds(scheduler: str) -> None:
    plan = TunePlan(space=TuneSpace(kp=(0.0, 0.2), kd=(0.75, 3.0)), speeds_mps=(1.5, 2.0, 2.5, 3.0, 3.5),
                    trials=3, budget=200, confirm_trials=5, nominal=NOMINAL, base_gains=(0.1, 1.5))
    local = tune(plan, jobs=2, trial_fn=fake_trial, progress=False)
    dask = tune(plan, trial_fn=fake_trial, progress=False, scheduler=scheduler)
    assert dask.as_dict() == local.as_dict()


def _dask_connects(monkeypatch: pytest.MonkeyPatch) -> list[object]:
    """The scheduler addresses Dask's own connect was given (it waits its whole timeout on a dead
    address): recorded instead of a wall-clock bound, which flakes under load."""
    calls: list[object] = []
    real = dask_runner.Client

    def recording(address: object, *args: object, **kwargs: object) -> object:
        calls.append(address)
        return real(address, *args, **kwargs)

    monkeypatch.setattr(dask_runner, "Client", recording)
    return calls


def test_that_an_unreachable_scheduler_fails_at_once_in_one_line(monkeypatch: pytest.MonkeyPatch) -> None:
    connects = _dask_connects(monkeypatch)
    with pytest.raises(UsageError) as err:
        run_sweep(small_plan(trials=1), None, trial_fn=fake_trial, progress=False,
                  scheduler="tcp://127.0.0.1:9")
    assert connects == []  # refused by the probe, before Dask's connect and its timeout
    assert "tcp://127.0.0.1:9" in str(err.value) and "\n" not in str(err.value)


def test_that_workers_on_another_flipflap_version_are_refused_naming_both(
        scheduler: str, monkeypatch: pytest.MonkeyPatch) -> None:
    theirs = dask_runner.flipflap_version()
    monkeypatch.setattr(dask_runner, "flipflap_version", lambda: "0.0.0+elsewhere")
    with pytest.raises(UsageError) as err:
        open_runner(1, scheduler, needs_core=False)
    assert f"runs flipflap {theirs}, this client 0.0.0+elsewhere" in str(err.value)


def test_that_a_worker_that_cannot_build_the_core_is_named_in_one_line() -> None:
    v = dask_runner.flipflap_version()
    reports = {"tcp://10.0.0.7:4001": {"version": v, "error": ""},
               "tcp://10.0.0.8:4001": {"version": v, "error": "ImportError: cannot build the flipflap core "
                                                              "extension: no compiler 'cc'"}}
    with pytest.raises(UsageError, match=r"worker tcp://10\.0\.0\.8:4001: cannot build the compiled core"):
        dask_runner.check_workers(reports, v)
    dask_runner.check_workers({"tcp://10.0.0.7:4001": {"version": v, "error": ""}}, v)


def test_that_each_worker_loads_the_compiled_core_before_the_first_trial(scheduler: str) -> None:
    runner = open_runner(1, scheduler, needs_core=True)
    try:
        loaded = runner.client.run(lambda: "sim_harness.core._ffcore" in sys.modules)
    finally:
        runner.close()
    assert list(loaded.values()) == [True, True]


def test_that_a_small_real_sweep_on_a_cluster_equals_the_local_one(tmp_path: Path, scheduler: str) -> None:
    plan = SweepPlan(SweepGrid(speeds_mps=(1.5,), wall_angles_deg=(0.0,), strategies=("flip-and-flap",)),
                     trials=4, seed=3, model="simplified")
    local = run_sweep(plan, None, jobs=1, progress=False)
    dask = run_sweep(plan, None, progress=False, scheduler=scheduler)
    assert dask.complete and _canon(dask.rows) == _canon(local.rows)


@pytest.mark.parametrize("bad", ["local:0", "local:x", "local:100000"])
def test_that_a_bad_local_cluster_size_is_refused(bad: str) -> None:
    with pytest.raises(UsageError, match="local:N needs N worker processes in 1..256"):
        open_runner(1, bad)


def test_that_without_dask_the_scheduler_flag_says_what_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed now raises ImportError
    monkeypatch.delitem(sys.modules, "sim_harness.studies.dask_runner", raising=False)
    with pytest.raises(UsageError) as err:
        open_runner(1, "local:2")
    assert "pip install 'flipflap[dask]'" in str(err.value) and "\n" not in str(err.value)
    assert "pip install -e '.[dask]'" in str(err.value) and "make setup" in str(err.value)


@pytest.mark.parametrize("address, message", [
    ("tcp://127.0.0.1:9", "connection refused, nothing listens on port 9"),
    ("tcp://no-such-host.invalid:8786", "unknown host 'no-such-host.invalid'"),
])
def test_that_a_refused_port_or_unknown_host_fails_at_once_not_after_the_timeout(
        address: str, message: str, monkeypatch: pytest.MonkeyPatch) -> None:
    # Dask's own connect waited its whole 5 s timeout on both (6.5-9.2 s as a process).
    connects = _dask_connects(monkeypatch)
    with pytest.raises(UsageError, match=message):
        open_runner(1, address, needs_core=False)
    assert connects == []


def test_that_a_server_that_is_not_dask_is_named_so_not_as_a_huge_allocation() -> None:
    import socket
    import threading

    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(4)

    def serve() -> None:
        try:
            while True:
                c, _ = srv.accept()
                c.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n" * 4)
                time.sleep(0.2)
                c.close()
        except OSError:
            return

    threading.Thread(target=serve, daemon=True).start()
    address = f"tcp://127.0.0.1:{srv.getsockname()[1]}"
    try:
        with pytest.raises(UsageError) as err:
            open_runner(1, address, needs_core=False)
    finally:
        srv.close()
    text = str(err.value)
    assert f"{address}: something at this address answered but is not a Dask scheduler" in text
    assert "EiB" not in text and "\n" not in text


@pytest.mark.parametrize("kind", ["silent", "http"])
def test_that_a_server_that_accepts_and_waits_fails_within_seconds_in_one_line(kind: str) -> None:
    # Dask's handshake read has no timeout: at such a server `sweep --scheduler` hung (120 s, 400 s).
    import http.server
    import socket
    import threading

    if kind == "http":
        srv = http.server.HTTPServer(("127.0.0.1", 0), http.server.BaseHTTPRequestHandler)
        threading.Thread(target=srv.serve_forever, daemon=True).start()
        port, stop = srv.server_address[1], srv.shutdown
    else:
        sock = socket.socket()
        sock.bind(("127.0.0.1", 0))
        sock.listen(4)
        port, stop = sock.getsockname()[1], sock.close
    address = f"tcp://127.0.0.1:{port}"
    t0 = time.monotonic()
    try:
        with pytest.raises(UsageError) as err:
            open_runner(1, address, needs_core=False)
    finally:
        stop()
    assert time.monotonic() - t0 < 2 * dask_runner.CONNECT_TIMEOUT_S
    text = str(err.value)
    assert f"{address}: something accepted the connection but sent nothing within" in text and "\n" not in text


def _ignores_sigint() -> bool:
    return signal.getsignal(signal.SIGINT) == signal.SIG_IGN


def test_that_a_local_clusters_workers_leave_ctrl_c_to_the_client() -> None:
    # They share the terminal's process group: without this each worker printed a traceback on Ctrl-C.
    runner = open_runner(1, "local:2", needs_core=False)
    try:
        assert list(runner.client.run(_ignores_sigint).values()) == [True, True]
    finally:
        runner.close()


def test_that_the_two_runners_do_not_import_each_other() -> None:
    import ast

    src = Path(dask_runner.__file__).read_text()
    imported = {n.module for n in ast.walk(ast.parse(src)) if isinstance(n, ast.ImportFrom)}
    assert "sim_harness.studies.runner" not in imported and "sim_harness.studies.execution" in imported
