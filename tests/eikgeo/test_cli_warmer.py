"""The background kernel warm-up of a cold run: which kernel groups, and the process's lifetime."""

import os
import signal
import sys
import time
from pathlib import Path

import pytest

import meshgeo.work
from eikgeo import cli
from eikgeo import registry as parts
from eikgeo.runtime import warm_up as kernel_warm_up
from eikgeo.runtime.warm_up import WARM_UPS, KernelWarmer, warm_up_order
from tests.eikgeo.test_cli import RUN, _all_parts, fake_part  # noqa: F401 (a fixture)


def test_every_part_names_only_known_kernel_groups():
    for part in parts.report_parts():
        assert set(part.kernels) <= set(WARM_UPS), part.name


def test_every_warm_up_runs():
    """Each warm-up is a plain call of the public API (fast once the kernels are compiled); a
    broken one would be skipped silently by `warm_up`, so call them here directly."""
    for function in WARM_UPS.values():
        function()


def test_the_mesh_warm_up_compiles_the_mds_kernels(tmp_path):
    """The mds part's embedding kernels are in the mesh group's warm-up (in a cold report the
    part compiled them itself: 3 s), so numba's cache holds them after it alone."""
    import subprocess

    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    subprocess.run([sys.executable, "-c", "from eikgeo.runtime.warm_up import WARM_UPS; "
                    "WARM_UPS['mesh']()"], env=env, check=True, timeout=600)
    for name in ("stress_and_gradient", "radius_sums", "great_circle"):
        assert any(tmp_path.rglob(f"_mds_kernels.{name}-*.nbi")), name
    assert any(tmp_path.rglob("_mesh_kernels.*.nbi"))


def test_warm_up_order_skips_what_the_run_compiles_first():
    by = parts.BY_NAME
    assert warm_up_order(parts.report_parts()) == ("paths", "mesh", "spectral", "volume")
    assert warm_up_order([by["tubes"]]) == ("paths",)  # the run starts with the volume march
    assert warm_up_order([by["mds"], by["maze"]]) == ("grid", "paths")
    assert warm_up_order([by["mds"]]) == ()
    assert warm_up_order([]) == ()


def _sigint_ignored(pid):
    status = Path(f"/proc/{pid}/status").read_text()
    mask = int(next(line for line in status.splitlines() if line.startswith("SigIgn")).split()[1],
               16)
    return bool(mask & (1 << (signal.SIGINT - 1)))


@pytest.mark.parametrize("error", [None, KeyboardInterrupt, ValueError])
def test_the_warm_up_process_ends_with_the_block(error):
    with pytest.raises(error) if error else _nothing():
        with KernelWarmer(("grid", "paths")) as warmer:
            process = warmer.process
            assert process.poll() is None
            if sys.platform.startswith("linux"):
                time.sleep(0.3)  # past the first lines of its program
                assert _sigint_ignored(process.pid)
                assert (os.getpriority(os.PRIO_PROCESS, process.pid)
                        == min(os.getpriority(os.PRIO_PROCESS, 0) + kernel_warm_up.WARM_UP_NICE,
                               19))
            if error:
                raise error
    assert process.poll() is not None and warmer.process is None


def test_no_process_for_no_groups():
    with KernelWarmer(()) as warmer:
        assert warmer.process is None


class _nothing:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


@pytest.mark.parametrize("cold, jobs, cores, idle, warms",
                         [(True, None, 2, 2.0, True), (False, None, 2, 2.0, False),
                          (True, ["--jobs", "1"], 2, 2.0, False), (True, None, 1, 1.0, False),
                          (True, ["--jobs", "2"], 1, 1.0, True), (True, None, 2, 0.7, False)])
def test_a_cold_run_warms_the_later_parts_kernels_while_its_parts_run(tmp_path, fake_part,  # noqa: F811
                                                                       monkeypatch, cold, jobs,
                                                                       cores, idle, warms):
    """Only with kernels to compile, more than one job (``--jobs``, else every core) and a core
    that nothing else keeps busy."""
    events = []

    class Recorder:
        def __init__(self, groups):
            events.append(("groups", tuple(groups)))

        def __enter__(self):
            events.append(("enter", len(module.CALLS)))
            return self

        def __exit__(self, *exc):
            events.append(("exit", len(module.CALLS)))
            return False

    monkeypatch.setattr(cli, "cold_kernels", lambda: {"fmm"} if cold else set())
    monkeypatch.setattr(cli, "KernelWarmer", Recorder)
    monkeypatch.setattr(meshgeo.work, "available_cores", lambda: cores)
    monkeypatch.setattr(cli, "idle_cores", lambda: idle)
    module = _all_parts(fake_part, RUN)
    assert cli.main(["report", "--out", str(tmp_path / "o"), "--no-cache", "--no-progress",
                     *(jobs or [])]) == 0
    n = len(parts.report_parts())
    groups = warm_up_order(parts.report_parts()) if warms else ()
    assert events == [("groups", groups), ("enter", 0), ("exit", n)]


def test_warm_up_stops_once_its_parent_has_ended(monkeypatch):
    called = []
    monkeypatch.setitem(kernel_warm_up.WARM_UPS, "grid", lambda: called.append("grid"))
    kernel_warm_up.warm_up(("grid",), parent=-1)  # not our parent: nothing runs
    kernel_warm_up.warm_up(("grid",), parent=kernel_warm_up.os.getppid())
    assert called == ["grid"]


def test_idle_cores_subtracts_the_load(monkeypatch):
    monkeypatch.setattr(kernel_warm_up, "available_cores", lambda: 2)
    monkeypatch.setattr(kernel_warm_up.os, "getloadavg", lambda: (0.5, 0.0, 0.0))
    assert kernel_warm_up.idle_cores() == 1.5
    monkeypatch.setattr(kernel_warm_up.os, "getloadavg", lambda: (3.5, 0.0, 0.0))
    assert kernel_warm_up.idle_cores() == 0.0


def test_interrupt_before_the_first_part_exits_130(tmp_path, monkeypatch, capsys):
    """Ctrl-C while the numba cache is scanned (before any part) is exit 130 and one line, not a
    traceback with exit -2."""
    from eikgeo import cli

    def interrupted():
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "cold_kernels", interrupted)
    assert cli.main(["maze", "--quick", "--out", str(tmp_path / "out"), "--no-cache"]) == 130
    assert capsys.readouterr().err.strip().endswith("eikgeo: interrupted")
