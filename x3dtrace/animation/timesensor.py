"""TimeSensor (ISO/IEC 19775-1 clause 8) evaluated in closed form at any time.

An offline renderer does not tick a clock; it asks "what has this sensor
emitted by time ``now``?" for each frame time.  :func:`timesensor_state`
answers from the field values and ``now`` alone, following X3D-NOTES.md
section 5, so frames can be rendered in any order and reproduced exactly.

The scene clock (project decision, Castle's "time origin at load"): time 0 is
the moment the scene is loaded, and SFTime field values are read on that
clock.  A TimeSensor with startTime 0 therefore starts at load.  This differs
from a browser, whose clock is seconds since 1970: there a *non-looping*
sensor with startTime 0 "never runs" (its startTime lies decades before load),
while here it runs once, from t = 0 to t = cycleInterval, and loop TRUE with
the default times is active from t = 0 in both.

Rules (notes section 5)
-----------------------
* Active from ``now >= startTime`` until the first of: ``stopTime`` (only if
  stopTime > startTime; otherwise it is ignored), the end of the one cycle
  when loop is FALSE, or never.  ``enabled`` FALSE: never active, nothing
  emitted.
* ``fraction_changed``: temp = e / cycleInterval, f = temp - floor(temp),
  1.0 if f == 0 and e > 0, else f, where e is the elapsed time excluding
  pauses (e = now - startTime without pauses).  So the value is 0 at
  startTime and exactly 1.0 at every startTime + N·cycleInterval.  (The notes
  write "now > startTime"; e > 0 is the same except for a sensor paused at its
  very start, which stays at 0.)
* A non-looping sensor's last tick sends fraction 1.0, then isActive FALSE
  (X_ITE); at ``now`` equal to or beyond that end the state is inactive with
  fraction 1.0.  A sensor stopped by stopTime keeps the values of a final tick
  exactly at stopTime.
* Pause and resume: paused when pauseTime <= now and pauseTime > resumeTime;
  resumed when resumeTime > pauseTime and resumeTime <= now.  The two fields
  are read as a schedule of events: a pauseTime or resumeTime later than
  ``now`` has not happened yet.  So pauseTime 2, resumeTime 3 pauses during
  [2, 3) (what a browser does when set_pauseTime arrives at 2 and
  set_resumeTime at 3), and for times <= now this is exactly the rule above.
  (X_ITE, given both values in the file at load, would never pause: it checks
  pauseTime > resumeTime when the values are set.)  A pause counts only if it
  falls while the sensor is active (startTime <= pauseTime < end).  While
  paused the fraction, time and elapsedTime are frozen; after the resume the
  fraction continues from its paused value, elapsedTime excludes the pause,
  and a non-looping cycle ends that much later.  stopTime is absolute: it
  stops the sensor at that instant, paused or not.
* ``cycleTime`` is the scene time at which the latest cycle began (startTime
  for the first cycle; boundary instants exactly, not the tick after).  When
  the sensor stops exactly on a cycle boundary, no new cycle begins there.
"""

from __future__ import annotations

import dataclasses
import math

from x3dtrace.model.errors import GeometryError

__all__ = ["TimeSensorState", "timesensor_state", "check_timesensor"]

_INF = math.inf


@dataclasses.dataclass(frozen=True)
class TimeSensorState:
    """What a TimeSensor has emitted by a given time (all floats are seconds).

    is_active    : isActive at ``now``.
    is_paused    : isPaused at ``now`` (only ever True while active).
    fraction     : the latest fraction_changed value emitted at or before now;
                   1.0 for a finished non-looping sensor; 0.0 if nothing was
                   emitted (check ``emitted``).
    time         : the latest ``time`` output (now while running, the pause
                   instant while paused, the end instant once stopped), or None.
    cycle_time   : scene time at which the latest cycle began, or None.
    elapsed_time : elapsedTime: running time since startTime excluding pauses
                   (frozen once stopped); 0.0 if nothing was emitted.
    emitted      : whether the sensor emitted any events at or before now; a
                   disabled sensor or one whose startTime is in the future has
                   emitted nothing and routes from it carry no value.
    """

    is_active: bool
    is_paused: bool
    fraction: float
    time: float | None
    cycle_time: float | None
    elapsed_time: float
    emitted: bool


_SILENT = TimeSensorState(is_active=False, is_paused=False, fraction=0.0, time=None,
                          cycle_time=None, elapsed_time=0.0, emitted=False)


def check_timesensor(cycle_interval: float) -> None:
    """Raise ``GeometryError("cycleInterval", ...)`` unless cycleInterval is finite and > 0."""
    ci = float(cycle_interval)
    if not (math.isfinite(ci) and ci > 0.0):
        raise GeometryError("cycleInterval",
                            f"must be a finite time > 0 seconds, not {cycle_interval!r}")


def _fraction(e: float, ci: float) -> float:
    # fmod, not e/ci − floor(e/ci): the quotient overflows for tiny intervals or huge times.
    f = math.fmod(e, ci) / ci
    if f < 0.0:
        f += 1.0
    return 1.0 if (f == 0.0 and e > 0.0) else min(f, 1.0)


def timesensor_state(now: float, *, cycle_interval: float = 1.0, loop: bool = False,
                     start_time: float = 0.0, stop_time: float = 0.0,
                     pause_time: float = 0.0, resume_time: float = 0.0,
                     enabled: bool = True) -> TimeSensorState:
    """State of a TimeSensor at scene time ``now`` (seconds since load, float).

    The keyword arguments are the node's fields (SFTime/SFBool, X3D defaults).
    Deterministic: depends on the arguments only.  Raises
    ``GeometryError("cycleInterval")`` for cycleInterval <= 0 (see
    :func:`check_timesensor`).  See the module docstring for the rules,
    including the project's clock origin (a startTime 0 sensor starts at load).
    """
    check_timesensor(cycle_interval)
    ci = float(cycle_interval)
    now = float(now)
    start = float(start_time)
    if not enabled or now < start:
        return _SILENT

    stop = float(stop_time) if float(stop_time) > start else _INF
    p0, r = float(pause_time), float(resume_time)
    pause_end = r if r > p0 else _INF                 # resume after the pause, or never
    end_unpaused = start + ci if not loop else _INF
    pause_valid = (r != p0) and start <= p0 < min(end_unpaused, stop)
    pause_len = (pause_end - p0) if pause_valid else 0.0

    natural_end = start + ci + pause_len if not loop else _INF
    t_end = min(natural_end, stop)
    ended = now >= t_end
    t = t_end if ended else now

    def effective(tt: float) -> float:
        e = tt - start
        if pause_valid:
            e -= max(0.0, min(tt, pause_end) - p0)
        return e

    e = effective(t)
    if ended and not loop and natural_end <= stop:
        fraction = 1.0
        e = ci
    else:
        fraction = _fraction(e, ci)
    is_paused = (not ended) and pause_valid and p0 <= now < pause_end
    time_out = min(t, p0) if is_paused else t

    if loop:
        temp = e / ci
        if math.isfinite(temp):
            n = math.floor(temp)
            if ended and n > 0 and temp == n:
                n -= 1                                 # no new cycle at the stop instant
            ec = n * ci                                # effective time of the cycle start
        else:
            # e/ci overflows (a cycleInterval of 5e-324, or t = 1e300 with 1e-300): the
            # cycle start is e less the exact remainder, with no quotient at all.
            r = math.fmod(e, ci)
            ec = e - (r + ci if r < 0 else r)
            if ended and ec > 0 and r == 0:
                ec -= ci
        cycle_time = start + ec
        if pause_valid and ec > p0 - start:
            cycle_time += pause_len
    else:
        cycle_time = start

    return TimeSensorState(is_active=not ended, is_paused=is_paused, fraction=fraction,
                           time=time_out, cycle_time=cycle_time, elapsed_time=e,
                           emitted=True)
