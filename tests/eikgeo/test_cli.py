"""The ``eikgeo`` command: subcommands built from eikgeo.registry and each part's OPTIONS, errors,
--jobs reaching the work, the cache location, the compile notice and the progress/ETA line."""

import concurrent.futures
import importlib
import importlib.util
import os
import subprocess
import sys
import threading
import uuid
from pathlib import Path

import pytest

import eikgeo
from eikgeo import cli, registry
from eikgeo import registry as parts
from eikgeo.report import build as report
from eikgeo.runtime import eta as eta_model
from eikgeo.runtime import warm_up
from eikgeo.runtime.cache import cache_location
from tests.conftest import REPO_ROOT, swap_part_module


# --------------------------------------------------------------------------- fake parts
@pytest.fixture
def fake_part(tmp_path, monkeypatch):
    """``install(source, names=("maze",))``: a module made of ``source`` becomes those parts.

    The module's ``CALLS`` list receives the keywords of each ``run`` call.
    """
    monkeypatch.syspath_prepend(str(tmp_path))

    def install(source, names=("maze",)):
        module_name = f"fake_part_{uuid.uuid4().hex}"
        (tmp_path / f"{module_name}.py").write_text(source)
        importlib.invalidate_caches()
        for name in names:
            swap_part_module(monkeypatch, name, module_name)
        return importlib.import_module(module_name)

    return install


RUN = '''
CALLS = []


def run(out_dir, *, quick=False, cache_dir=None, progress=True, n_jobs=None, **options):
    CALLS.append(dict(out_dir=str(out_dir), quick=quick, cache_dir=cache_dir, progress=progress,
                      n_jobs=n_jobs, **options))
    return {"part": "p", "title": "t", "figures": [], "numbers": {"x": 1}, "answers": [],
            "data_source": "fake"}
'''

WITH_OPTIONS = '''
from eikgeo.runtime.options import ASSETS, Option, positive_int
OPTIONS = (ASSETS, Option("count", "how many", positive_int, metavar="N"),
           Option("tag", "repeatable", repeat=True))
''' + RUN


def _all_parts(install, source=RUN):
    return install(source, names=[p.name for p in parts.report_parts()])


# --------------------------------------------------------------------------- the one list
def test_parts_are_listed_once():
    assert list(parts.BY_NAME) == [p.name for p in parts.PARTS]
    assert all(p.module == "eikgeo.parts." + p.name.replace("-", "_") for p in parts.PARTS)
    assert [p.name for p in parts.report_parts()] == [p.name for p in parts.PARTS if p.in_report]
    assert not hasattr(report, "PART_MODULES") and not hasattr(report, "PART_OPTIONS")
    assert not hasattr(cli, "HELP") and not hasattr(cli, "TYPICAL_SECONDS")


def test_list(capsys):
    assert cli.main(["list"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in out] == [p.name for p in parts.all_parts()]


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"eikgeo {eikgeo.__version__}"
    assert eikgeo.__version__ not in ("", "unknown")          # the installed distribution's


def test_bare_command_prints_usage_and_exits_2(capsys):
    assert cli.main([]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.startswith("usage: eikgeo")
    assert "a command is required" in captured.err


def test_python_dash_m_eikgeo():
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT))
    proc = subprocess.run([sys.executable, "-m", "eikgeo", "--version"], capture_output=True,
                          text=True, env=env, cwd=REPO_ROOT, timeout=120)
    assert proc.returncode == 0 and proc.stdout.strip() == f"eikgeo {eikgeo.__version__}"
    proc = subprocess.run([sys.executable, "-m", "eikgeo"], capture_output=True, text=True, env=env,
                          cwd=REPO_ROOT, timeout=120)
    assert proc.returncode == 2 and proc.stderr.startswith("usage: eikgeo")


@pytest.mark.parametrize("command", ["report", *[p.name for p in parts.all_parts()]])
def test_every_subcommand_has_help(command, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main([command, "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    for flag in ("--out", "--quick", "--jobs", "--no-progress", "--cache-dir", "--no-cache"):
        assert flag in text
    options = cli.report_options() if command == "report" else cli.options_of(command)
    for option in options:
        assert option.flag in text, option.flag


def test_report_has_the_in_report_options_once():
    flags = [o.flag for o in cli.report_options()]
    assert "--assets" in flags and "--faust" in flags and len(flags) == len(set(flags))
    assert "--image" not in flags


# --------------------------------------------------------------------------- options
def test_report_options_parse(tmp_path):
    args = cli.build_parser().parse_args(
        ["report", "--out", str(tmp_path / "o"), "--assets", str(tmp_path), "--faust",
         str(tmp_path),
         "--quick", "--jobs", "3"])
    assert args.command == "report" and args.out == tmp_path / "o" and args.assets == tmp_path
    assert args.quick and args.jobs == 3


def test_segment_options_parse(tmp_path):
    image = tmp_path / "x.png"
    image.write_bytes(b"x")
    args = cli.build_parser().parse_args(
        ["segment", "--out", str(tmp_path), "--image", str(image), "--box", "1, 2,30,40", "--sigma",
         "1.5"])
    assert args.image == [image] and args.box == [(1, 2, 30, 40)] and args.sigma == 1.5


def test_options_not_given_are_absent(tmp_path):
    args = cli.build_parser().parse_args(["segment", "--out", str(tmp_path)])
    assert not hasattr(args, "image") and not hasattr(args, "box") and args.jobs is None


def _one_line_error(capsys):
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


@pytest.mark.parametrize("argv, message", [
    (["report", "--out", "o", "--jobs", "0"], "argument --jobs: must be a positive integer; got 0"),
    (["report", "--out", "o", "--jobs", "two"], "must be a positive integer; got 'two'"),
    (["maze", "--out", "o", "--assets", "/no/such/dir"], "/no/such/dir does not exist"),
    (["segment", "--out", "o", "--box", "1,2,3"], "must be four numbers X0,Y0,X1,Y1"),
    (["segment", "--out", "o", "--sigma", "-1"], "must be a finite number > 0"),
    (["segment", "--out", "o", "--image", "/no/such.png"], "/no/such.png does not exist"),
    (["pool"], "the following arguments are required: --out"),
    (["pool", "--out", "o", "--cache-dir", "c", "--no-cache"], "not allowed with argument"),
    (["nosuch"], "invalid choice: 'nosuch'"),
])
def test_bad_options_exit_2_with_one_line(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(argv)
    assert exc.value.code == 2
    line = _one_line_error(capsys)
    assert message in line and "--help" in line


@pytest.mark.parametrize("argv, refused", [
    (["mds", "--image", "x.png"], "--image x.png"),           # an image part's option
    (["pool", "--box", "1,2,3,4"], "--box 1,2,3,4"),
    (["report", "--sigma", "2"], "--sigma 2"),                # not an in_report option
])
def test_an_option_of_another_part_is_refused(tmp_path, argv, refused, capsys):
    out = tmp_path / "o"
    assert cli.main([*argv, "--out", str(out)]) == 2
    line = _one_line_error(capsys)
    assert line == (f"eikgeo {argv[0]}: error: eikgeo {argv[0]} does not take {refused} "
                    f"(see eikgeo {argv[0]} --help)")
    assert not out.exists()


def test_box_without_image_is_refused(tmp_path, capsys):
    assert cli.main(["segment", "--out", str(tmp_path / "o"), "--box", "1,2,30,40"]) == 2
    assert "--box needs --image" in _one_line_error(capsys)


def test_out_must_be_a_directory(tmp_path, capsys):
    file = tmp_path / "f"
    file.write_text("x")
    assert cli.main(["pool", "--out", str(file)]) == 2
    assert "is not a directory" in _one_line_error(capsys)


def test_declared_options_reach_run_only_when_given(tmp_path, fake_part, capsys):
    module = fake_part(WITH_OPTIONS)
    out = tmp_path / "o"
    assert cli.main(["maze", "--out", str(out), "--no-cache", "--no-progress"]) == 0
    assert cli.main(["maze", "--out", str(out), "--no-cache", "--no-progress", "--count", "3",
                     "--tag", "a", "--tag", "b", "--assets", str(tmp_path)]) == 0
    first, second = module.CALLS
    assert set(first) == {"out_dir", "quick", "cache_dir", "progress", "n_jobs"}
    assert second["count"] == 3 and second["tag"] == ["a", "b"] and second["assets"] == tmp_path
    # a module is read from its OPTIONS alone: another part's --image is refused
    assert cli.main(["maze", "--out", str(out), "--image", "x.png"]) == 2
    assert "does not take --image" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        cli.main(["maze", "--out", str(out), "--count", "0"])
    assert exc.value.code == 2 and "--count: must be a positive integer" in capsys.readouterr().err


def test_report_passes_each_part_only_its_in_report_options(tmp_path, fake_part):
    module = _all_parts(fake_part, WITH_OPTIONS)
    assert cli.main(["report", "--out", str(tmp_path / "o"), "--no-cache", "--no-progress",
                     "--assets", str(tmp_path)]) == 0
    assert len(module.CALLS) == len(parts.report_parts())
    assert all(call["assets"] == tmp_path and "count" not in call for call in module.CALLS)
    with pytest.raises(SystemExit):                       # --count is not an in_report option
        cli.build_parser(["report"]).parse_args(["report", "--out", "o", "--count", "2"])


def test_a_part_option_named_like_a_common_one_is_a_programming_error(fake_part):
    fake_part('from eikgeo.runtime.options import Option\nOPTIONS = (Option("jobs", "clash"),)\n'
              + RUN)
    with pytest.raises(ValueError, match="option --jobs clashes with the common option"):
        cli.build_parser(["maze"])


def test_options_must_be_option_objects(fake_part):
    fake_part('OPTIONS = ("--image",)\n' + RUN)
    with pytest.raises(TypeError,
                       match=r"OPTIONS must hold eikgeo.runtime.options.Option; found str"):
        cli.build_parser(["maze"])


def test_input_error_is_one_line_and_leaves_nothing(tmp_path, fake_part, capsys):
    fake_part("from eikgeo import InputError\n"
              "def run(out_dir, **kw):\n"
              "    (out_dir / 'maze').mkdir(parents=True)\n"
              "    raise InputError('maze image not found: /x/maze.png does not exist')\n")
    out = tmp_path / "new" / "o"
    assert cli.main(["maze", "--out", str(out), "--no-cache", "--no-progress"]) == 2
    assert _one_line_error(capsys) == "eikgeo: maze image not found: /x/maze.png does not exist"
    assert not out.exists()


# --------------------------------------------------------------------------- --jobs
@pytest.mark.parametrize("jobs", [None, 1, 2])
def test_jobs_reaches_run(tmp_path, fake_part, jobs):
    module = fake_part(RUN)
    argv = ["maze", "--out", str(tmp_path / "o"), "--no-cache", "--no-progress"]
    assert cli.main(argv + ([] if jobs is None else ["--jobs", str(jobs)])) == 0
    assert module.CALLS[-1]["n_jobs"] == jobs


MESH_WORK = '''
import meshgeo
from eikgeo.runtime import mesh_cache as _mesh_cache


def run(out_dir, *, quick=False, cache_dir=None, progress=True, n_jobs=None):
    v, f = meshgeo.icosphere(2)
    d = _mesh_cache.geodesic_matrix(v, f, cache_dir, n_jobs=n_jobs)
    evals, _ = _mesh_cache.spectrum(v, f, 6, "half_cotangent", cache_dir, n_jobs=n_jobs)
    return {"part": "p", "title": "t", "figures": [], "data_source": "",
            "numbers": {"d": float(d.max()), "l1": float(evals[1])}, "answers": []}
'''


@pytest.fixture
def pool_spy(monkeypatch):
    """Records ``max_workers`` of every thread pool and the threads that ran its tasks."""
    pools, threads = [], set()
    init, submit = (concurrent.futures.ThreadPoolExecutor.__init__,
                    concurrent.futures.ThreadPoolExecutor.submit)

    def spy_init(self, max_workers=None, *args, **kwargs):
        pools.append(max_workers)
        init(self, max_workers, *args, **kwargs)

    def spy_submit(self, fn, *args, **kwargs):
        def task(*a, **k):
            threads.add(threading.get_ident())
            return fn(*a, **k)
        return submit(self, task, *args, **kwargs)

    monkeypatch.setattr(concurrent.futures.ThreadPoolExecutor, "__init__", spy_init)
    monkeypatch.setattr(concurrent.futures.ThreadPoolExecutor, "submit", spy_submit)
    return pools, threads


@pytest.mark.parametrize("jobs", [1, 2])
def test_jobs_sets_the_threads_fmm_and_spectral_use(tmp_path, fake_part, pool_spy, monkeypatch,
                                                    jobs):
    import fmm
    import spectral

    seen = {}
    for module, name in ((fmm, "geodesic_matrix"), (spectral, "laplacian_spectrum")):
        real = getattr(module, name)

        def spy(*args, _real=real, _name=name, **kwargs):
            seen[_name] = kwargs.get("n_jobs", kwargs.get("workers"))
            return _real(*args, **kwargs)

        monkeypatch.setattr(module, name, spy)
    fake_part(MESH_WORK)
    pools, threads = pool_spy
    assert cli.main(["maze", "--out", str(tmp_path / "o"), "--no-cache", "--no-progress",
                     "--jobs", str(jobs)]) == 0
    assert seen == {"geodesic_matrix": jobs, "laplacian_spectrum": jobs}
    assert all(p is not None and p <= jobs for p in pools)
    if jobs == 1:
        assert len(threads - {threading.get_ident()}) <= 1 and all(p == 1 for p in pools)
    else:
        assert 2 in pools and len(threads) <= 2              # fmm marched on a pool of two


# --------------------------------------------------------------------------- cache location
def test_cache_location_precedence(tmp_path, monkeypatch):
    monkeypatch.setattr("eikgeo.runtime.cache.platformdirs.user_cache_dir",
                        lambda name: str(tmp_path / "platform" / name))
    env = {"EIKGEO_CACHE": str(tmp_path / "env")}
    assert cache_location(tmp_path / "flag", environ=env) == tmp_path / "flag"
    assert cache_location(None, environ=env) == tmp_path / "env"
    assert cache_location(None, environ={}) == tmp_path / "platform" / "eikgeo"
    assert cache_location(None, environ={"EIKGEO_CACHE": ""}) == tmp_path / "platform" / "eikgeo"
    assert cache_location(tmp_path / "flag", no_cache=True, environ=env) is None
    (tmp_path / "file").write_text("x")
    with pytest.raises(ValueError, match="EIKGEO_CACHE.*exists and is not a directory"):
        cache_location(None, environ={"EIKGEO_CACHE": str(tmp_path / "file")})


@pytest.mark.parametrize("flags, env, expected", [
    ([], None, "platform"), ([], "env", "env"), (["--cache-dir", "{tmp}/flag"], "env", "flag"),
    (["--no-cache"], "env", None),
])
def test_the_cache_reaches_run_and_stays_out_of_out(tmp_path, fake_part, monkeypatch, flags, env,
                                                    expected):
    monkeypatch.setattr("eikgeo.runtime.cache.platformdirs.user_cache_dir",
                        lambda name: str(tmp_path / "platform"))
    if env is None:
        monkeypatch.delenv("EIKGEO_CACHE", raising=False)
    else:
        monkeypatch.setenv("EIKGEO_CACHE", str(tmp_path / env))
    module = fake_part(RUN)
    out = tmp_path / "out"
    argv = ["maze", "--out", str(out), "--no-progress", *[f.format(tmp=tmp_path) for f in flags]]
    assert cli.main(argv) == 0
    cache = module.CALLS[-1]["cache_dir"]
    assert cache == (None if expected is None else tmp_path / expected)
    assert sorted(p.name for p in out.iterdir()) == ["report.html", "report.pdf", "results.json"]


# --------------------------------------------------------------------------- notices and ETA
def test_report_kernel_modules_exist_and_hold_cached_kernels():
    # a renamed or removed module must not leave the cold check looking at nothing
    for package, modules in warm_up.REPORT_KERNEL_MODULES.items():
        folder = Path(importlib.util.find_spec(package).origin).parent
        for module in modules:
            source = folder / f"{module}.py"
            assert source.is_file(), source
            assert "cache=True" in source.read_text(encoding="utf-8"), source


def test_kernels_compiled_reads_numba_index_files(tmp_path, monkeypatch):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    package = f"kern_{uuid.uuid4().hex}"
    (tmp_path / package).mkdir()
    (tmp_path / package / "__init__.py").write_text("")
    (tmp_path / package / "_k.py").write_text("@njit(cache=True)\ndef f(x):\n    return x\n")
    (tmp_path / package / "plain.py").write_text("x = 1\n")
    # only ever compiled inside its callers: numba writes no index file for it
    (tmp_path / package / "_inlined.py").write_text('@njit(cache=True, inline="always")\ndef '
                                                    'g(x):\n    return x\n')
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.invalidate_caches()
    assert not warm_up.kernels_compiled((package,)) and warm_up.cold_kernels((package,
                                                                              "json")) == {package}
    (tmp_path / package / "__pycache__").mkdir()
    (tmp_path / package / "__pycache__" / "_k.f-1.py311.nbi").write_bytes(b"")
    assert warm_up.kernels_compiled((package,))
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "numba"))
    assert not warm_up.kernels_compiled((package,))
    (tmp_path / "numba" / "deep" / package).mkdir(parents=True)
    (tmp_path / "numba" / "deep" / package / "_k.f-1.py311.nbi").write_bytes(b"")
    assert warm_up.kernels_compiled((package,))


@pytest.mark.parametrize("cold", [True, False])
def test_compile_notice_once_before_the_first_part_and_progress_lines(tmp_path, fake_part,
                                                                      monkeypatch, capsys, cold):
    monkeypatch.setattr(cli, "cold_kernels", lambda: {"fmm"} if cold else set())
    _all_parts(fake_part)
    assert cli.main(["report", "--out", str(tmp_path / "o"), "--no-cache"]) == 0
    lines = capsys.readouterr().err.strip().splitlines()
    notices = [line for line in lines if "compiling the numerical kernels" in line]
    assert notices == (["eikgeo: compiling the numerical kernels (first run only, about a minute)"]
                       if cold else [])
    if cold:
        assert lines[0] == notices[0]
    steps = [line for line in lines if line.startswith("[")]
    assert [s.split()[1] for s in steps] == [p.name for p in parts.report_parts()]
    assert "left" not in steps[0] and all("left)" in s for s in steps[1:])
    assert steps[-1].startswith(f"[{len(parts.report_parts())}/{len(parts.report_parts())}] "
                                f"{parts.report_parts()[-1].name} (")


#: Seconds per part of two ``eikgeo report --quick`` runs on this machine (busy, 2 cores; from
#: their results.json): numba's cache cold for every package, and cold for spectral only.
RECORDED_RUNS = [
    ({"maze": 176.4, "pool": 7.2, "segment": 22.6, "mds": 180.9, "fps": 47.9, "spectral": 58.9,
      "classify": 28.6, "scale-invariance": 8.4}, True),
    ({"maze": 9.8, "pool": 6.2, "segment": 39.6, "mds": 42.1, "fps": 15.6, "spectral": 38.6,
      "classify": 37.8, "scale-invariance": 15.4}, {"spectral"}),
]


@pytest.mark.parametrize("seconds, cold", RECORDED_RUNS, ids=["cold", "spectral cold"])
def test_eta_within_2x_after_the_first_part_on_recorded_runs(seconds, cold):
    names = list(seconds)
    eta = eta_model.Eta(names, dict.fromkeys(names, "quick"), cold=cold)
    assert eta.remaining() is None
    for k, name in enumerate(names[:-1]):
        eta.finished(name, seconds[name])
        truth = sum(seconds[n] for n in names[k + 1:])
        assert 0.5 * truth <= eta.remaining() <= 2 * truth, (name, eta.remaining(), truth)


def test_eta_adds_compile_time_only_for_cold_packages():
    names = ["maze", "mds", "spectral"]
    quick = {p.name: p.typical_seconds["quick"] for p in parts.PARTS if p.typical_seconds}
    warm = eta_model.Eta(names, dict.fromkeys(names, "quick"))
    assert warm.expected == {n: quick[n] for n in names}
    spectral_cold = eta_model.Eta(names, dict.fromkeys(names, "quick"), cold={"spectral"})
    assert spectral_cold.expected == {"maze": quick["maze"], "mds": quick["mds"],
                                      "spectral": quick["spectral"]
                                      + registry.BY_NAME["spectral"].compile_seconds[1]["quick"]}


def test_eta_scales_with_the_machine():
    names = ["maze", "pool", "classify"]
    for speed in (0.5, 1, 4):
        eta = eta_model.Eta(names, dict.fromkeys(names, "real"))
        eta.finished("maze", speed * registry.BY_NAME["maze"].typical_seconds["real"])
        expected = speed * (registry.BY_NAME["pool"].typical_seconds["real"]
                            + registry.BY_NAME["classify"].typical_seconds["real"])
        assert eta.remaining() == pytest.approx(expected)


@pytest.mark.parametrize("seconds, text", [(4.4, "4 s"), (61, "1 min 01 s"), (3725, "1 h 02 min")])
def test_duration(seconds, text):
    assert eta_model.format_duration(seconds) == text


def test_missing_inputs_of_every_part_are_named_before_any_work(tmp_path, fake_part, capsys):
    module = _all_parts(fake_part, WITH_OPTIONS + '''

def missing_inputs(assets=None, **options):
    if assets is None:
        return []
    return [f"{name} not found: {assets / name} does not exist" for name in ("maze.png", "pool.mat")
            if not (assets / name).exists()]
''')
    out = tmp_path / "o"
    assert cli.main(["report", "--out", str(out), "--no-cache", "--no-progress",
                     "--assets", str(tmp_path)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines == [f"eikgeo: maze.png not found: {tmp_path / 'maze.png'} does not exist",
                     f"eikgeo: pool.mat not found: {tmp_path / 'pool.mat'} does not exist"]
    assert module.CALLS == [] and not out.exists()
    (tmp_path / "maze.png").write_bytes(b"x")
    (tmp_path / "pool.mat").write_bytes(b"x")
    assert cli.main(["report", "--out", str(out), "--no-cache", "--no-progress",
                     "--assets", str(tmp_path)]) == 0
    assert len(module.CALLS) == len(parts.report_parts())
