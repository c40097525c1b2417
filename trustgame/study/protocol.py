"""The Protocol: the UI-agnostic state machine of a whole session, an orchestrator of step kinds.

A driver (the Textual app, the headless bot, the fast simulator) reads ``protocol.step`` (a view-model
from ``steps.py``), shows it and calls ``protocol.answer(value)``. What each step shows, accepts and
records is its step kind's business (``step_kinds.py``, which says how to add one); what the session has
accumulated is in ``session_state.py``. The Protocol walks the plan, measures response times on a
monotonic clock and records through the ``SessionRecorder``: every answer is an event in
``events.jsonl``, written first (the log is the source of truth), then the kind's rows, each fsynced
before the next step exists. Resuming replays the logged answers through the same kinds with recording
off, so the agent, the missions and every later row are exactly what an uninterrupted run would give
(times included: a row records when its answer was logged). Before it writes anything, a resume checks
that every CSV holds exactly the rows the log implies, in order (``integrity.agreement``): it repairs
only what the log proves — a torn last line, rows missing at the end of a CSV (a crash between the log
and the rows) — and refuses anything else (``integrity.SessionDisagrees``, naming the file and the
first bad line). A session whose log holds every answer is completed (a crash between the last answer
and ``status = completed``); one whose files disagree never is.

**Recording failures** are handled in one place, :meth:`Protocol._recording`: a ``StorageError`` (disk
full, read-only remount …; it is an ``OSError``) while answering, withdrawing or suspending leaves the
Protocol *broken*: it refuses further answers with a message saying to restart, and the session on disk
stays consistent and resumable. The error propagates: the driver decides what the participant sees.
:meth:`Protocol.suspend` and :meth:`Protocol.close` release the participant's lock even then.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime
import functools
import logging
import time
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

from trustgame import __version__
from trustgame.engine import generate_mission
from trustgame.study import assignment, environment, integrity, jumps, participants, schema, step_kinds, steps
from trustgame.study.config import StudyConfig
from trustgame.study.interruptions import Interruptions, Opened, left_at
from trustgame.study.reader import SessionInfo, read_event_log, read_table
from trustgame.study.recorder import SessionRecorder
from trustgame.study.session_state import SessionState
from trustgame.study.storage import StorageError, repair_torn_tail
from trustgame.study.timestamps import format_utc as _utc, utc_now

log = logging.getLogger(__name__)


class Protocol:
    """One participant's session. Build with :meth:`start`; drive with :attr:`step` and :meth:`answer`."""

    def __init__(self, study: StudyConfig, recorder: SessionRecorder, lock: participants.ParticipantLock | None,
                 *, clock: Callable[[], float] = time.monotonic, resuming: bool = False):
        self.study = study
        self.recorder = recorder
        self._lock = lock
        self._clock = clock
        self._kinds = step_kinds.SEQUENCE
        self._plan = step_kinds.plan(study, self._kinds)
        self._pos = 0
        self._interludes: list[step_kinds.Planned] = []  # on-resume steps still to show
        self._resumed: tuple[steps.Step, bool] | None = None  # the resumed step and whether its clock ran
        self._state = SessionState(study, recorder, clock)
        self._shown_at = clock()
        self._terminal_size: list[int] | None = None  # as this process last showed the session
        self._gaps = Interruptions(self._shown_at)
        self._clock_held = False  # an interruption stopped the mission clock, which was running
        self._broken = ""
        self.notice = lock.notice if lock is not None and lock.notice else ""
        self.order_index = self._state.order_index
        self.strategy_order = self._state.strategy_order
        self._step: steps.Step
        self._events: tuple[dict[str, Any], ...] = ()  # the log a resume replayed, and its answers
        self._answers: tuple[dict[str, Any], ...] = ()
        self._shown_log: dict[tuple[Any, ...], dict[str, Any]] = {}
        self.diverged: integrity.Problem | None = None
        """After :meth:`rebuild`: the first logged step this version's engine does not reproduce, or None."""
        if not resuming:  # a resume enters the first step while replaying
            self._step = self._enter()

    # -- construction ---------------------------------------------------------------------------------
    @classmethod
    def start(cls, study: StudyConfig, sessions_root: Path | str, participant_id: str, run_mode: str,
              order: int | None = None, *, clock: Callable[[], float] = time.monotonic,
              simulated: Mapping[str, Any] | None = None, recruitment: Mapping[str, Any] | None = None) -> Protocol:
        """Start a new session, or resume this participant's in-progress one (same run mode).

        ``recruitment``: the panel link's record for a new session's session.json
        (``Recruitment.participant``); a resumed session keeps the one it started with.

        ``simulated`` (run mode sim only) is the simulated participant's true traits, recorded in a new
        session's session.json (``simdriver.participant_record``). Raises ``ValueError`` (bad ID, run
        mode or order), ``participants.SessionLocked`` (already running) or ``StorageError`` (not
        writable, disk full). Nothing is written before all checks pass.
        """
        participants.validate_participant_id(participant_id)
        participants.validate_run_mode(run_mode)
        if simulated is not None and run_mode != "sim":
            raise ValueError(f"a simulated participant's traits belong to run mode sim, not {run_mode}")
        root = Path(sessions_root)
        lock = participants.acquire(root, run_mode, participant_id)
        try:
            existing = assignment.session_to_resume(root, run_mode, participant_id)
            if existing is not None:
                return cls._resume(existing, lock, clock)
            missions = [generate_mission(study.model, study.seed, j).to_dict() for j in range(1, study.missions + 1)]
            extra: dict[str, Any] = {"missions": missions, "environment": environment.detect()}
            if simulated is not None:
                extra["simulated_participant"] = dict(simulated)
            if recruitment is not None:
                extra["recruitment"] = dict(recruitment)
            recorder = assignment.new_session(root, run_mode, participant_id, study, order, extra)
            proto = cls(study, recorder, lock, clock=clock)
            proto.recorder.append_event("start", order_index=proto.order_index,
                                        strategy_order=list(proto.strategy_order))
            return proto
        except BaseException:
            participants.release(lock)
            raise

    @classmethod
    def rebuild(cls, session_dir: Path | str, *, lock: participants.ParticipantLock | None = None,
                clock: Callable[[], float] = time.monotonic) -> Protocol:
        """The session as its event log leaves it, read-only: every logged answer replayed through the step
        kinds with the session's own study (not today's file), nothing written. The rows the log implies
        are in ``derived_rows``, the ``session.json`` updates in ``_state.session_updates``.

        ``ValueError`` if the folder is incomplete, its config does not match its hash, or the log does
        not follow the study's plan."""
        recorder = SessionRecorder.open(Path(session_dir))
        study = StudyConfig.from_dict(recorder.info["config"])
        proto = cls(study, recorder, lock, clock=clock, resuming=True)
        proto._events = read_event_log(recorder.path).events
        answer_kinds = step_kinds.replayed_events(proto._kinds) | {jumps.JUMP_EVENT}
        proto._answers = tuple(e for e in proto._events if e.get("kind") in answer_kinds and "key" in e)
        proto._shown_log = {(e.get("kind"), *e["key"]): e for e in reversed(proto._events)
                            if isinstance(e.get("key"), list)}  # the first showing of each step
        with proto._state.replay():
            proto._step = proto._enter()
            for event in proto._answers:
                expected = list(proto._plan[proto._pos].key) if proto._pos < len(proto._plan) else None
                if event["key"] != expected:
                    raise ValueError(f"{recorder.path / schema.EVENTS_FILE}: event seq {event.get('seq')} answers "
                                     f"{event['key']} where the study's next step is {expected or 'none'}")
                if event.get("kind") == jumps.JUMP_EVENT:
                    proto._replay_jump(event)
                    continue
                proto._shown_at = clock() - float(event.get("rt_s") or 0.0)
                proto._apply(event["value"], event.get("rt_s"), event.get("mission_clock_s"), event.get("utc"),
                             event.get("interrupted_s"))
        return proto

    @property
    def derived_rows(self) -> dict[str, list[dict[str, Any]]]:
        """Per CSV, the rows the event log implies (after :meth:`rebuild`)."""
        return {name: self._state.derived.get(name, []) for name in schema.CSV_FILES}

    @classmethod
    def _resume(cls, session_dir: Path, lock: participants.ParticipantLock, clock: Callable[[], float]) -> Protocol:
        """Rebuild from the log, check that every CSV agrees with it (``SessionDisagrees`` otherwise, with
        nothing written), repair what a crash left (torn last lines, rows the log implies at the end of
        a CSV), then continue — or complete the session when the log holds every answer."""
        proto = cls.rebuild(session_dir, lock=lock, clock=clock)
        recorder, study, events = proto.recorder, proto.study, proto._events
        if proto.diverged is not None:  # carrying on would give the participant another agent
            raise integrity.SessionDisagrees(session_dir, [dataclasses.replace(
                proto.diverged, message=f"{proto.diverged.message}, so this version can't resume it exactly")])
        info = SessionInfo.from_dict(Path(session_dir), recorder.info)
        tables = {name: read_table(session_dir, name) for name in schema.CSV_FILES}
        checked = {name: integrity.check_csv(session_dir / name, table, info, study, proto.derived_rows[name])
                   for name, table in tables.items()}
        bad = [p for found in checked.values() for p in found.problems if not p.repairable and not p.note]
        if bad:
            raise integrity.SessionDisagrees(session_dir, bad)
        repaired = {}
        for name, table in tables.items():
            if table.torn_tail:
                repair_torn_tail(session_dir / name)
            if checked[name].missing:
                recorder.append_rows(name, list(checked[name].missing))
                repaired[name] = len(checked[name].missing)
        current = proto._plan[proto._pos] if proto._pos < len(proto._plan) else None
        if current is not None and current.kind.shown_event is not None and not any(
                e.get("kind") == current.kind.shown_event and e.get("key") == list(current.key) for e in events):
            proto._log_shown(current)  # the step was built during replay, so it was not logged yet
        proto._shown_at = clock()
        proto.recorder.append_event("resume", at_step=proto._at_step(), replayed=len(proto._answers),
                                    **({"repaired_rows": repaired} if repaired else {}),
                                    environment=environment.detect())
        lagging = {k: v for k, v in proto._state.session_updates.items() if recorder.info.get(k) != v}
        if proto.finished:  # the log holds every answer: finish what a kill interrupted (issue 10.2)
            proto._complete(next((e for e in events if e.get("kind") == "end"), None), **lagging)
        elif lagging:
            recorder.update_session(**lagging)
        proto._interludes = [] if proto.finished else step_kinds.on_resume(study, proto._kinds)
        if proto._interludes:  # shown first, with the mission clock paused
            ms, proto._state.resumed_at = proto._state.mission, current.key if current else None
            proto._state.left_utc = left_at(events, {k.event for k in proto._kinds})
            proto._resumed = (proto._step, ms is not None and ms.clock.running)
            if ms is not None:
                ms.clock.pause()
            proto._step = proto._enter()
        return proto

    # -- public API -----------------------------------------------------------------------------------
    @property
    def step(self) -> steps.Step:
        return self._step

    @property
    def participant_id(self) -> str:
        return self.recorder.participant_id

    @property
    def run_mode(self) -> str:
        return self.recorder.run_mode

    @property
    def session_dir(self) -> Path:
        return self.recorder.path

    @property
    def finished(self) -> bool:
        return isinstance(self._step, steps.End)

    @functools.cached_property
    def _measures_interruptions(self) -> bool:
        """Whether the session's rows record interrupted seconds (a session recorded before they were
        measured keeps its header: its rows have no such column). Fixed for the session: read once, not
        on every answer."""
        version = self.recorder.info.get("schema_version")
        return "decision_interrupted_s" in schema.csv_columns(schema.TRIALS_FILE, version)

    @property
    def progress(self) -> tuple[int, int]:
        """(answered steps, total steps)."""
        return self._pos, len(self._plan)

    def answer(self, value: Any, *, age_s: float = 0.0) -> steps.Step:
        """Record the answer to the current step and advance. ``ValueError`` if it is not valid for it;
        ``StorageError`` if it could not be recorded (see *Recording failures* above).

        ``age_s``: how long before this call the participant gave the answer (a driver that stamps its
        input events passes now − the event's time), so the response time ends at the input itself,
        not when its handler ran; it never reaches back before the step was shown."""
        if self.finished:
            raise ValueError("the session is over: no step to answer")
        at = self._at(age_s, self._shown_at)
        self._apply(value, at - self._shown_at, None, at=at)
        return self._step

    def terminal_resized(self, width: int, height: int) -> None:
        """The session is shown on a terminal of ``width`` × ``height`` characters (the driver says so
        when it starts and at every change): the first size it is ever shown at goes into
        ``session.json`` (``environment.terminal_size``), every later one — a resize, or a resumed
        process's terminal — is a ``resize`` event. ``StorageError`` if it could not be recorded."""
        size = [int(width), int(height)]
        if size == self._terminal_size or self.finished or self._broken:
            return
        first, self._terminal_size = self._terminal_size is None, size
        env = self.recorder.info.get("environment")
        with self._recording():
            if first and isinstance(env, dict) and env.get("terminal_size") is None:
                self.recorder.update_session(environment={**env, "terminal_size": size})
            else:
                self.recorder.append_event("resize", width=size[0], height=size[1])

    def jump(self, target: str, mission: int | None = None) -> steps.Step:
        """Pilot sessions: skip ahead to ``target`` (``jumps.NEXT_SITE``, ``MISSION_END``, or ``MISSION``
        with ``mission``), logged as a ``jump`` event; what it skips is never recorded as played
        (``trustgame.study.jumps``). ``ValueError`` saying why it can't jump there; ``StorageError`` as
        for :meth:`answer`."""
        if self.run_mode not in jumps.JUMP_RUN_MODES:
            raise ValueError(f"jumps are for pilot sessions only (this is a {self.run_mode} session)")
        if self.finished:
            raise ValueError("the session is over: nowhere to jump")
        if self._interludes:
            raise ValueError("the resume notice comes first: answer it, then jump")
        with self._recording():
            j = jumps.plan_jump(self._plan, self._pos, target, mission, self.study.missions)
            self._state.log(jumps.JUMP_EVENT, key=list(self._plan[self._pos].key), **j.fields())
            self._land(j)
            self._shown_at = self._clock()
            self._gaps.new_window(self._shown_at)
            if self._gaps.active:
                self._hold_clock(self._shown_at)
        return self._step

    def jump_problem(self, target: str, mission: int | None = None) -> str | None:
        """Why :meth:`jump` to ``target`` can't be made now, or None (what a driver greys out)."""
        if self.run_mode not in jumps.JUMP_RUN_MODES or self.finished or self._interludes or self._broken:
            return "no jump here"
        try:
            jumps.plan_jump(self._plan, self._pos, target, mission, self.study.missions)
        except ValueError as exc:
            return str(exc)
        return None

    @property
    def mission_now(self) -> int:
        """The mission the current step belongs to (0 before the first)."""
        return jumps.mission_of(self._plan, self._pos)

    def _replay_jump(self, event: Mapping[str, Any]) -> None:
        """Replaying: the logged jump lands where the plan says it does (else the log does not fit)."""
        try:
            j = jumps.plan_jump(self._plan, self._pos, str(event.get("target")), event.get("mission"),
                                self.study.missions)
        except ValueError as exc:
            raise ValueError(f"{self.recorder.path / schema.EVENTS_FILE}: event seq {event.get('seq')} jumps from "
                             f"{event['key']}: {exc}") from None
        if list(j.to_key) != event.get("to"):
            raise ValueError(f"{self.recorder.path / schema.EVENTS_FILE}: event seq {event.get('seq')} jumps to "
                             f"{event.get('to')}, but the study's plan lands at {list(j.to_key)}")
        self._land(j)

    def _land(self, j: jumps.Jump) -> None:
        ms = self._state.mission
        if ms is not None:
            ms.clock.pause()
            if ms.position in j.cut_missions:
                ms.cut = True
        self._pos = j.to
        self._step = self._enter()

    # -- interruptions ----------------------------------------------------------------------------
    def interruption_began(self, cause: str, *, age_s: float = 0.0) -> None:
        """Something took the current step away from the participant (``schema.INTERRUPTION_CAUSES``):
        the mission clock stops until :meth:`interruption_ended`, and the seconds count in the answer's
        ``interrupted_s``. A cause already open goes on (ignored); after the End there is nothing to
        interrupt. ``age_s`` as in :meth:`answer`."""
        if cause not in schema.INTERRUPTION_CAUSES:
            raise ValueError(f"unknown interruption {cause!r} (one of {', '.join(schema.INTERRUPTION_CAUSES)})")
        if self.finished or self._broken:
            return
        now = self._clock()
        t = self._at(age_s, float("-inf"), now)
        if self._gaps.begin(Opened(cause, t, self._utc_at(t, now), tuple(self._shown_key()))):
            self._hold_clock(max(t, self._shown_at))

    def interruption_ended(self, cause: str, *, age_s: float = 0.0) -> dict[str, Any] | None:
        """The step is back: log the interruption (one ``interruption`` event) and return it; None if
        ``cause`` was not open. ``StorageError`` if it could not be logged."""
        opened = self._gaps.open.get(cause)
        if opened is None or self._broken:
            return None
        now = self._clock()
        t = self._at(age_s, opened.start, now)
        _, nothing_open = self._gaps.end(cause, t)
        if nothing_open:
            self._release_clock(t)
        return self._log_interruption(opened, t, now)

    @property
    def open_interruptions(self) -> tuple[str, ...]:
        """The causes of the interruptions under way (the mission clock stands still meanwhile)."""
        return tuple(self._gaps.open)

    def mission_clock(self) -> float:
        """The mission clock's reading now (what the site screen shows), 0 outside a mission."""
        return self._state.mission_clock()

    def _end_interruptions(self) -> None:
        """The session stops (suspend, withdraw): log the interruptions still open, ending now."""
        for cause in list(self._gaps.open):
            self.interruption_ended(cause)

    def _log_interruption(self, opened: Opened, t: float, now: float) -> dict[str, Any]:
        where = self._shown_key()
        with self._recording():
            return self.recorder.append_event(
                "interruption", cause=opened.cause, start_utc=opened.start_utc, end_utc=self._utc_at(t, now),
                duration_s=t - opened.start, step=list(opened.step),
                **({"end_step": where} if where != list(opened.step) else {}))

    def _hold_clock(self, t: float) -> None:
        ms = self._state.mission
        if ms is not None and ms.clock.running:
            ms.clock.pause(at=t)
            self._clock_held = True

    def _release_clock(self, t: float) -> None:
        ms = self._state.mission
        if self._clock_held and ms is not None:
            ms.clock.start(at=t)
        self._clock_held = False

    def _at(self, age_s: float, earliest: float, now: float | None = None) -> float:
        """The clock time ``age_s`` before ``now``, never before ``earliest``."""
        now = self._clock() if now is None else now
        return max(now - max(0.0, float(age_s)), earliest)

    def _utc_at(self, t: float, now: float) -> str:
        """The wall-clock time of clock time ``t`` (``now`` is the clock's reading at this moment)."""
        return _utc(utc_now() - datetime.timedelta(seconds=max(0.0, now - t)))

    def withdraw(self) -> steps.End:
        """The participant stops: recorded as ``withdrawn``; everything recorded so far is kept."""
        step = self._step
        if not isinstance(step, steps.End):
            self._end_interruptions()
            with self._recording():
                self.recorder.append_event("withdraw", at_step=self._at_step())
                self.recorder.update_session(status="withdrawn", withdrawn_utc=_utc())
                step = self._end(completed=False)
        return step

    def suspend(self, reason: str) -> None:
        """The process is about to stop (SIGHUP, SIGTERM, window closed): log it; the session stays
        ``in_progress`` and resumable. Completed steps are already on disk. The lock is released even
        when the log can't be written (a ``StorageError`` then propagates)."""
        try:
            if not self.finished and not self._broken:  # broken: the failure has been reported already
                self._end_interruptions()
                with self._recording():
                    self.recorder.append_event("suspend", reason=reason, at_step=self._at_step())
        finally:
            self.close()

    def close(self) -> None:
        """Release the participant's lock and close the files (idempotent; never raises: a lock file
        that can't be removed, e.g. on a read-only disk, is taken over as stale by the next start)."""
        lock, self._lock = self._lock, None
        if lock is not None:
            try:
                participants.release(lock)
            except OSError as exc:
                log.warning("could not remove the lock file %s: %s", lock.path, exc)
        self.recorder.close()

    # -- the state machine ----------------------------------------------------------------------------
    @contextlib.contextmanager
    def _recording(self) -> Iterator[None]:
        """Every write of a live session happens inside this block (see *Recording failures* above)."""
        if self._broken:
            raise StorageError(f"recording failed earlier ({self._broken}); restart to resume the session")
        try:
            yield
        except StorageError as exc:
            self._broken = str(exc)
            raise

    def _apply(self, value: Any, rt: float | None, mission_clock: float | None, utc: str | None = None,
               interrupted: float | None = None, *, at: float | None = None) -> None:
        """Validate → log the answer (the source of truth) → commit (state and rows) → enter the next step.

        Live, ``at`` is when the answer was given (the clock's time). Replaying, ``rt``, ``mission_clock``,
        ``utc`` and ``interrupted`` are the logged answer's."""
        with self._recording():
            planned, state = self._current(), self._state
            kind, key = planned.kind, planned.key
            value = kind.validate(self.study, key, value)
            extra: dict[str, Any] = {}
            if at is not None:
                interrupted = self._gaps.covered(at)
                extra["interrupted_s"] = interrupted
            if state.mission is not None:
                extra["mission_clock_s"] = state.mission.clock.read(at)
            logged = state.log(kind.event, key=list(key), value=value, rt_s=rt, **extra)
            state.answer_utc = logged["utc"] if logged is not None else (utc or _utc())
            state.answer_interrupted_s = interrupted if self._measures_interruptions else None
            if mission_clock is not None and state.mission is not None:
                state.mission.clock.set(mission_clock)
            self._release_clock(self._clock() if at is None else at)  # the step's own clock rules apply
            kind.commit(state, key, value, rt)
            if self._interludes:
                self._interludes.pop(0)
            else:
                self._pos += 1
            self._step = self._enter()
            self._shown_at = self._clock()
            self._gaps.new_window(self._shown_at)
            if self._gaps.active:  # an interruption goes on into the next step: its clock stands still too
                self._hold_clock(self._shown_at if at is None else at)

    def _enter(self) -> steps.Step:
        """The current step's view-model (its kind entered and, when live, its showing logged), or the End."""
        state = self._state
        if self._resumed is not None and not self._interludes:  # back at the step the session resumed at
            (step, clock_ran), self._resumed = self._resumed, None
            if clock_ran and state.mission is not None:
                state.mission.clock.start()
            return step
        if self._pos == len(self._plan):
            if not state.replaying:  # a resume completes the session once the replay is over
                self._complete(None)
            return self._end(completed=True)
        planned = self._current()
        if planned.mission is not None and (state.mission is None or state.mission.position != planned.mission):
            state.begin_mission(planned.mission)
        planned.kind.enter(state, planned.key)
        if not state.replaying:
            self._log_shown(planned)
        elif self.diverged is None:
            self._check_reproduced(planned)
        return planned.kind.view(state, planned.key)

    def _check_reproduced(self, planned: step_kinds.Planned) -> None:
        """Replaying: the step is what its logged showing recorded (the agent believed the same)."""
        logged = self._shown_log.get((planned.kind.shown_event, *planned.key))
        why = planned.kind.reproduces(self._state, planned.key, logged) if logged is not None else None
        if why is not None and logged is not None:
            recorded = dict(self.recorder.info.get("versions") or {}).get("trustgame", "an unknown version")
            self.diverged = integrity.Problem(
                self.recorder.path / schema.EVENTS_FILE,
                f"event seq {logged.get('seq')} ({' '.join(map(str, planned.key))}): {why}: the session was "
                f"recorded by an agent that computed differently (trustgame {recorded}; this is {__version__})")

    def _complete(self, end: dict[str, Any] | None, **session_updates: Any) -> None:
        """Every planned step is answered: log the ``end`` (unless ``end`` is the one already logged), then
        mark ``session.json`` completed, at the end's time. The log first, so a kill between the two
        leaves a session that resume completes."""
        if end is None:
            end = self.recorder.append_event("end", completed=True)
        self.recorder.update_session(**session_updates, status="completed", completed_utc=end["utc"])

    def _current(self) -> step_kinds.Planned:
        return self._interludes[0] if self._interludes else self._plan[self._pos]

    def _log_shown(self, planned: step_kinds.Planned) -> None:
        if planned.kind.shown_event is not None:
            self.recorder.append_event(planned.kind.shown_event, key=list(planned.key),
                                       **planned.kind.shown(self._state, planned.key))

    def _end(self, completed: bool) -> steps.End:
        code = schema.participant_code(self.recorder.session_id)
        text = self.study.texts.end if completed else self.study.texts.ui("end.withdrawn")
        record = self.recorder.info.get("recruitment")
        handoff = (self.study.recruitment.handoff(completed, self.recorder.participant_id, record)
                   if self.study.recruitment is not None and isinstance(record, Mapping) else None)
        self._step = steps.End(participant_code=code, completed=completed, text=text, handoff=handoff)
        return self._step

    def _at_step(self) -> list[Any]:
        """Where the session is in its plan: the planned step to answer next, or ["end"]."""
        return list(self._plan[self._pos].key) if self._pos < len(self._plan) else ["end"]

    def _shown_key(self) -> list[Any]:
        """The step shown now: an on-resume notice while one is up, else :meth:`_at_step`."""
        return list(self._interludes[0].key) if self._interludes else self._at_step()
