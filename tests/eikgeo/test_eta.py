"""The overall time left (`eikgeo.runtime.eta`) on the part and mesh times of recorded cold runs.

Each ``tests/data/eta/*.json`` is what ``EIKGEO_ETA_RECORD=FILE eikgeo report …`` wrote
(`Eta.record`): the parts in order, and every event (a part's mesh done, a part finished) with
its seconds. The estimator is replayed on those times, not on a clock, and compared with the
truth (the seconds the recorded run still took) at every update the command line prints: the
line before each part, and the overall notices at `NOTICE_AT` of classify's meshes.
"""

import json
import math
from pathlib import Path

import pytest

from eikgeo.runtime import eta as eta_model
from tests.eikgeo.test_cli import fake_part  # noqa: F401 - the fixture

RECORDS = sorted((Path(__file__).parents[1] / "data" / "eta").glob("*.json"))
#: The tolerance of issue #22: every update within 25 % of the truth.
TOLERANCE = 0.25
#: What the printed estimate resolves: format_duration prints whole seconds.
RESOLUTION_SECONDS = 1.0


def replay(record):
    """``[(what, estimate, truth)]`` at every update the command line prints for ``record``."""
    parts = record["parts"]
    cold = record["cold"] if record["cold"] is not True else True
    eta = eta_model.Eta(parts, record["kinds"], cold=set(cold) if cold is not True else True)
    finished = {e[0]: e[3] for e in record["events"] if e[1] is None}
    total = sum(finished[p] for p in parts)
    before = {p: sum(finished[q] for q in parts[:k]) for k, p in enumerate(parts)}
    updates = []
    events = record["events"]
    for k, (part, done, count, seconds, _) in enumerate(events):
        if done == "cold":  # applied with the update before this part (below)
            continue
        if done is None:
            eta.finished(part, seconds)
            if part != parts[-1]:
                after = events[k + 1] if k + 1 < len(events) else None
                if after is not None and after[1] == "cold":  # what the run knew before it
                    eta.warmed(after[0], after[2])
                updates.append((f"before {parts[parts.index(part) + 1]}", eta.remaining(),
                                total - before[part] - seconds))
            continue
        eta.progress(part, done, count, seconds)
        marks = {max(1, math.ceil(q * count)) for q in eta_model.NOTICE_AT}
        if count >= eta_model.MIN_ITEMS_FOR_NOTICES and done in marks and done < count:
            updates.append((f"{part} {done}/{count}", eta.remaining(),
                            total - before[part] - seconds))
    return updates


@pytest.mark.parametrize("path", RECORDS, ids=[p.stem for p in RECORDS])
def test_time_left_within_the_bound_at_every_update_of_a_recorded_cold_run(path):
    record = json.loads(path.read_text())
    updates = replay(record)
    assert len(updates) >= len(record["parts"]) - 1
    # a record may loosen the bound, saying why in its "about" (a load that fell during the run)
    tolerance = record.get("tolerance", TOLERANCE)
    assert tolerance == TOLERANCE or "load" in record["about"]
    # the time left as the command line prints it (whole seconds, format_duration), within the
    # tolerance or within that one-second resolution (the last part's 2 s are printed as 1 or 2)
    wrong = [(what, round(left), round(truth)) for what, left, truth in updates
             if abs(round(left) - truth) > max(tolerance * truth, RESOLUTION_SECONDS)]
    assert not wrong, (f"{path.name}: (update, estimate, truth) off by more than "
                       f"{100 * tolerance:.0f} %: {wrong}")


def test_recorded_runs_exist():
    assert RECORDS, "tests/data/eta holds no recorded run"


def test_progress_of_the_running_part_moves_the_estimate():
    names = ["maze", "classify", "tubes"]
    eta = eta_model.Eta(names, dict.fromkeys(names, "real"))
    eta.finished("maze", eta.expected["maze"])
    assert eta.remaining() == pytest.approx(eta.expected["classify"] + eta.expected["tubes"])
    share = eta_model.items_share("classify")
    # classify's meshes go twice as slowly as expected: the estimate follows as they finish
    slow = 2 * eta.expected["classify"] * share
    left = []
    for done in (25, 50, 75, 100):
        eta.progress("classify", done, 100, slow * done / 100)
        left.append(eta.remaining())
    truth = [2 * eta.expected["classify"] * (1 - share * d / 100) + eta.expected["tubes"]
             for d in (25, 50, 75, 100)]
    errors = [abs(a - b) / b for a, b in zip(left, truth)]
    assert max(errors) < 0.05
    eta.finished("classify", 2 * eta.expected["classify"])
    assert eta.running is None


def test_the_running_part_follows_its_recent_rate():
    # 50 meshes at 10 s, then the machine frees up: 2 s each; the time left follows the new rate
    eta = eta_model.Eta(["classify"], {"classify": "real"})
    seconds = 0.0
    for done in range(1, 81):
        seconds += 10.0 if done <= 50 else 2.0
        eta.progress("classify", done, 100, seconds)
    share = eta_model.items_share("classify")
    items_left = 20 * 2.0
    assert eta.remaining() == pytest.approx(items_left + (1 - share) / share * seconds / 80 * 100)


def test_notices_are_written_at_the_quarters(capsys):
    names = ["classify", "tubes"]
    eta = eta_model.Eta(names, dict.fromkeys(names, "real"))
    lines = []
    now = [0.0]
    listener = eta_model.overall_notices(eta, "classify", 0.0, lines.append, clock=lambda: now[0])
    for done in range(1, 101):
        now[0] = 3.0 * done
        listener("classify: meshes", done, 100)
    assert [line.split()[1] for line in lines] == ["25/100", "50/100", "75/100"]
    assert lines[0].startswith("classify: 25/100 meshes, about ")
    assert all("left in all" in line for line in lines)
    assert len(eta.events) == 100 and eta.running == ("classify", 100, 100, 300.0)


def test_record_round_trips(tmp_path):
    names = ["maze", "classify"]
    eta = eta_model.Eta(names, dict.fromkeys(names, "real"), cold={"fmm"})
    eta.finished("maze", 3.0)
    eta.progress("classify", 1, 2, 1.0)
    eta.record(tmp_path / "r.json", load_average=[1.0, 1.0, 1.0])
    data = json.loads((tmp_path / "r.json").read_text())
    assert data["parts"] == names and data["cold"] == ["fmm"] and len(data["events"]) == 2
    assert data["events"][0][:4] == ["maze", None, None, 3.0]


MESHES = '''
from eikgeo.runtime import engine


def run(out_dir, *, quick=False, cache_dir=None, progress=True, n_jobs=None, **options):
    with engine.mesh_progress(20, progress=False, desc="meshes") as bar:
        for _ in range(20):
            bar.advance()
    return {"part": "p", "title": "t", "figures": [], "numbers": {"x": 1}, "answers": [],
            "data_source": "fake"}
'''


def test_report_writes_the_overall_time_left_during_a_part_and_records_it(
        tmp_path, fake_part, monkeypatch, capsys):  # noqa: F811
    from eikgeo import cli
    from eikgeo import registry as parts

    monkeypatch.setattr(cli, "cold_kernels", set)
    fake_part(MESHES, names=[p.name for p in parts.report_parts()])
    monkeypatch.setenv(eta_model.RECORD_ENV, str(tmp_path / "record.json"))
    assert cli.main(["report", "--out", str(tmp_path / "o"), "--no-cache"]) == 0
    lines = [line for line in capsys.readouterr().err.splitlines() if "left in all" in line]
    # three notices (a quarter, half, three quarters of the 20 meshes) in every part
    assert len(lines) == 3 * len(parts.report_parts())
    assert lines[0].startswith(f"{parts.report_parts()[0].name}: 5/20 meshes, about ")
    record = json.loads((tmp_path / "record.json").read_text())
    assert record["parts"] == [p.name for p in parts.report_parts()]
    steps = [e for e in record["events"] if e[1] is not None]
    assert len(steps) == 20 * len(parts.report_parts()) and record["load_average"]


def test_a_part_compiled_by_the_warm_up_loses_its_compile_seconds():
    parts = ["maze", "spectral", "validation"]
    eta = eta_model.Eta(parts, {p: "real" for p in parts}, cold={"fmm", "spectral"})
    with_compile, maze = eta.expected["validation"], eta.expected["maze"]
    eta.finished("maze", maze)
    eta.warmed("spectral", {"spectral"})  # the background process compiled fmm's kernels
    warm = eta_model.expected_seconds("validation", "real", cold=set())
    assert warm < with_compile and eta.expected["validation"] == warm
    assert eta.expected["maze"] == maze  # a finished part keeps what it was expected to take
    assert eta.events[-1] == ["spectral", "cold", ["spectral"], None, None]
