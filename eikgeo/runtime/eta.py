"""The time left across the parts of a run, for the progress line between parts.

:class:`Eta` takes each part's typical seconds from its `eikgeo.registry.Part` record (plus its
compile seconds when numba's cache is cold) and scales the remaining parts' by the ratio measured
over expected of the finished ones.
"""

import json
import math
import time
from pathlib import Path

from eikgeo.registry import BY_NAME

#: Environment variable naming a file where `eikgeo report` records its parts' and meshes' times.
RECORD_ENV = "EIKGEO_ETA_RECORD"
#: Seconds assumed for a part the registry has no typical time for.
UNKNOWN_PART_SECONDS = 10
#: Items whose rate sets a running part's time left (:meth:`Eta.progress`).
RECENT_ITEMS = 25
#: Share of a part's items done from which its own rate, not its expected seconds, is trusted.
TRUST_RATE_AT = 0.1
#: Shares of a part's items at which the overall time left is written (:func:`overall_notices`).
NOTICE_AT = (0.25, 0.5, 0.75)
#: A bar with fewer items writes no such line (its own bar is enough).
MIN_ITEMS_FOR_NOTICES = 8


def data_kind(quick, options):
    """``"quick"``, ``"real"`` (a part given data options) or ``"builtin"``."""
    if quick:
        return "quick"
    return "real" if options else "builtin"


def format_duration(seconds):
    """``"42 s"``, ``"3 min 05 s"`` or ``"1 h 02 min"``."""
    seconds = int(round(seconds))
    if seconds < 60:
        return f"{seconds} s"
    minutes, seconds = divmod(seconds, 60)
    if minutes < 60:
        return f"{minutes} min {seconds:02d} s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes:02d} min"


def expected_seconds(name, kind, *, cold=False):
    """Typical seconds of part ``name`` on data ``kind``, with its compile seconds when ``cold``
    (True: every package's kernels are cold; a set: those packages')."""
    part = BY_NAME.get(name)
    if part is None:
        return UNKNOWN_PART_SECONDS
    seconds = part.typical_seconds.get(kind, UNKNOWN_PART_SECONDS)
    if part.compile_seconds is not None:
        package, compile_seconds = part.compile_seconds
        if isinstance(compile_seconds, dict):  # by kind of data
            compile_seconds = compile_seconds.get(kind, 0)
        if cold is True or (cold and package in cold):
            seconds += compile_seconds
    return seconds


class Eta:
    """Expected time left across parts: the typical seconds of the remaining parts, scaled by the
    ratio measured/expected of the finished ones; while a part runs, its own per-item progress
    (classify's meshes) tells its time left.

    Parameters
    ----------
    parts : sequence of str
        The parts to run, in order.
    kinds : dict
        ``part -> "quick" | "builtin" | "real"`` (`eikgeo.registry.DATA_KINDS`).
    cold : bool or set of str
        The packages whose kernels numba must compile (`eikgeo.runtime.warm_up.cold_kernels`;
        True: all): add the parts' compile seconds.

    Notes
    -----
    The ratio is ``Σ measured / Σ expected`` over the finished parts (a prior pulling it
    towards 1 was tried: on the recorded runs, all on a busy machine, it made every early
    estimate worse). A running part that reported ``done`` of
    ``total`` items after ``t`` seconds is expected to take ``t · total / done`` for its items,
    which are :attr:`eikgeo.registry.Part.items_share` of its time: its items left at the rate of
    its last :data:`RECENT_ITEMS` items (the load changes during a run), plus the rest of the
    part at its mean rate; blended with its expected seconds until :data:`TRUST_RATE_AT` of its
    items are done.
    Before each part the run rescans numba's cache (:meth:`warmed`): a part whose kernels the
    background warm-up compiled meanwhile is no longer expected to compile them.
    ``tests/eikgeo/test_eta.py`` checks it on the part and mesh times recorded in cold runs.
    """

    def __init__(self, parts, kinds, *, cold=False):
        self.kinds = {part: kinds.get(part, "builtin") for part in parts}
        self.cold: bool | list = True if cold is True else sorted(cold or ())
        self.started_cold = self.cold  # what the record keeps: the cold packages at the start
        self.expected = {part: expected_seconds(part, self.kinds[part], cold=cold)
                         for part in parts}
        self.measured = {}
        self.running = None
        self._steps = []
        #: Every event with the estimate it gave: ``[part, done, total, seconds, left]`` per
        #: progress step (``done = total = None`` when the part finished), and
        #: ``[part, "cold", packages, None, None]`` before a part (:meth:`warmed`), for
        #: :meth:`record`.
        self.events = []

    @property
    def running_part(self):
        """The name of the part reporting progress, or None."""
        return None if self.running is None else self.running[0]

    def warmed(self, part, cold):
        """Before ``part`` starts, the packages still ``cold`` (`eikgeo.runtime.warm_up.
        cold_kernels`): the background warm-up may have compiled a later part's kernels, so the
        parts not started lose the compile seconds of packages no longer cold."""
        cold = sorted(cold)
        if self.cold is True or set(cold) != set(self.cold):
            self.cold = cold
            for name in self.expected:
                if name not in self.measured and name != self.running_part:
                    self.expected[name] = expected_seconds(name, self.kinds[name], cold=set(cold))
        self.events.append([part, "cold", cold, None, None])

    def finished(self, part, seconds):
        self.measured[part] = float(seconds)
        self.events.append([part, None, None, float(seconds), self.remaining()])
        if self.running_part == part:
            self.running = None

    def progress(self, part, done, total, seconds):
        """Part ``part`` (running) has finished ``done`` of its ``total`` items in ``seconds``."""
        if self.running_part != part or done < self.running[1]:
            self._steps = []
        self._steps.append((int(done), float(seconds)))
        self.running = (part, int(done), int(total), float(seconds))
        self.events.append([part, int(done), int(total), float(seconds), self.remaining()])

    def record(self, path, **about):
        """Write the parts, the expected seconds and :attr:`events` to ``path`` (JSON) with
        ``about`` (the load average, the command): the recorded runs `tests/eikgeo/test_eta.py`
        checks the estimator on (``EIKGEO_ETA_RECORD=FILE eikgeo report …``)."""
        data = {"parts": list(self.expected), "kinds": self.kinds, "cold": self.started_cold,
                "expected": self.expected, "events": self.events, **about}
        Path(path).write_text(json.dumps(data, indent=1), encoding="utf-8")

    def ratio(self):
        """Measured over expected seconds of the finished parts (1 before the first one)."""
        if not self.measured:
            return 1.0
        expected = max(sum(self.expected[p] for p in self.measured), 1e-9)
        return sum(self.measured.values()) / expected

    def remaining(self):
        """Seconds expected for the parts not finished, or None before the first one finishes
        (or reports progress)."""
        if not self.measured and self.running is None:
            return None
        ratio = self.ratio()
        running = self.running_part
        left = ratio * sum(s for p, s in self.expected.items()
                           if p not in self.measured and p != running)
        if running is not None:
            left += self._running_left(ratio)
        return left

    def _running_left(self, ratio):
        part, done, total, seconds = self.running
        guess = ratio * self.expected.get(part, UNKNOWN_PART_SECONDS)
        if done <= 0 or total <= 0:
            return max(guess - seconds, 0.0)
        share = items_share(part)
        # the recent rate (the last RECENT_ITEMS items): the machine's load changes during a run
        recent = [(d, t) for d, t in self._steps if d >= done - RECENT_ITEMS]
        (d0, t0), (d1, t1) = recent[0], recent[-1]
        rate = (t1 - t0) / (d1 - d0) if d1 - d0 >= 2 else seconds / done
        by_rate = seconds + rate * (total - done) + (1.0 - share) / share * seconds / done * total
        weight = min(done / (TRUST_RATE_AT * total), 1.0)
        return max((1.0 - weight) * guess + weight * by_rate - seconds, 0.0)


def overall_notices(eta, part, started, write, *, clock=None):
    """A :func:`eikgeo.runtime.engine.listen` er for the running ``part`` (started at ``started``
    on ``clock``, default `time.perf_counter`): each step updates ``eta`` with the part's
    progress, and at :data:`NOTICE_AT` of its items ``write`` gets a line with the overall time
    left."""
    clock = clock or time.perf_counter

    def listener(label, done, total):
        eta.progress(part, done, total, clock() - started)
        marks = {max(1, math.ceil(q * total)) for q in NOTICE_AT}
        if total >= MIN_ITEMS_FOR_NOTICES and done in marks and done < total:
            left = eta.remaining()
            what = (label or "").removeprefix(part).lstrip(": -") or "items"
            write(f"{part}: {done}/{total} {what}, about {format_duration(left)} left in all")

    return listener


def items_share(part):
    """The share of ``part``'s seconds spent in its per-item progress (1 when unknown)."""
    record = BY_NAME.get(part)
    return getattr(record, "items_share", None) or 1.0
