"""A command's work in a child process that the command watches, so that no unit can take a run down silently.

The ``railcosim`` command forks once, at its start: the child does the work, the parent waits and watches a small
record in memory shared with the child (``CallRecord``). Before every call into a unit the child notes which unit,
which FMI call and the simulation time, and counts the call (the master's C kernel does the same through the
record it is given: a few stores per call). So when the child

- returns from a unit's call into a process that is gone (a unit called ``exit()``), or dies by a signal (a unit
  called ``abort()`` or crashed), the parent says so, naming the unit, the call and the time, and exits with 1;
- sits in one unit call longer than the bound (``--call-timeout``), the parent stops it and says which call hung.

Either way the parent removes what the child left: its private temporary folder (where the units were unpacked)
and the partial result of its output folder, whose lock the OS has freed. A SIGTERM sent to the command is passed on to
the child, which ends as an interrupt does (`end_on_signal`, `stop_if_ended`), with exit code 143; a child that
has not ended ``ENDED_GRACE_S`` later is killed, and cleaned up after. A SIGHUP passed on ends the child at once. A
command killed from outside (SIGKILL, which it cannot pass on) takes its child with it (``die_with_parent``), and
the child its figure drawer; its private folder, which none of them could remove, the next command removes
(`_private_folder`). A unit cannot run code in the parent:
the parent never loads one. Units: seconds.
"""

from __future__ import annotations

import ctypes
import logging
import mmap
import os
import pickle
import shutil
import signal
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable, TypeVar

__all__ = ["CallRecord", "call_record", "note_kernel", "note_call", "end_call", "run_supervised", "CALLS",
           "die_with_parent", "reap", "fork_safe", "in_child", "Later", "ChildEnded", "end_on_signal",
           "ended_by", "stop_if_ended", "ENDED_GRACE_S"]

log = logging.getLogger(__name__)
T = TypeVar("T")

CALLS = {1: "fmi2SetReal", 2: "fmi2SetRealInputDerivatives", 3: "fmi2DoStep", 4: "fmi2GetReal",
         5: "fmi2GetReal (record)"}  # the C kernel's call codes (kernel.c)
DEFAULT_CALL_TIMEOUT_S = 300.0
# how long a child that was passed SIGTERM may take to end (its exit handlers, its partial result
# removed) before its supervisor kills it
ENDED_GRACE_S = 10.0


class CallRecord(ctypes.Structure):
    """The unit call in progress (``Failure`` in kernel.c): the kernel's slot, the call's code, the status
    of a failed call, whether a call is in progress, the simulation time (s) and a count of calls."""

    _fields_ = [("slot", ctypes.c_int), ("call", ctypes.c_int), ("status", ctypes.c_int), ("in_call", ctypes.c_int),
                ("time", ctypes.c_double), ("seq", ctypes.c_long)]


class _Shared(ctypes.Structure):
    _fields_ = [("record", CallRecord), ("finished", ctypes.c_int), ("kernel", ctypes.c_int),
                ("ended", ctypes.c_int), ("text", ctypes.c_char * 8000)]


_SHARED: _Shared | None = None  # set in a supervised child
_ENDED = {"signal": 0}  # the signal that asked this process to end (`end_on_signal`)


def end_on_signal(signum, frame) -> None:
    """A signal handler (SIGTERM's): end the command as an interrupt does, so that its exit handlers run (unpacked
    units removed, the output folder's lock freed), and remember why.

    The SystemExit it raises lands wherever Python is, and some places do not pass it on: a C extension's module
    initialisation turns it into an ImportError, a finaliser or a ctypes callback prints it and goes on. So the
    signal is also kept: `stop_if_ended`, at the run's checkpoints (the master's progress reports, an answer from
    `in_child`'s child), raises it again, and a command that was asked to end never ends as a success of its
    work it did not finish."""
    _ENDED["signal"] = signum
    raise SystemExit(128 + signum)


def ended_by() -> int:
    """The signal that asked this command to end: the one this process got (`end_on_signal`), or the one its
    supervisor passed on (which a child forked before it sees too); 0 if none."""
    return _ENDED["signal"] or (_SHARED.ended if _SHARED is not None else 0)


def stop_if_ended() -> None:
    """Raise SystemExit(128 + signal) if the command was asked to end (`ended_by`): a checkpoint of long work."""
    signum = ended_by()
    if signum:
        raise SystemExit(128 + signum)


def call_record() -> CallRecord:
    """The record the C kernel writes its calls and failures into: the shared one under supervision."""
    return _SHARED.record if _SHARED is not None else CallRecord()


def note_kernel(labels: list[str]) -> None:
    """The C kernel is about to run these slots (labels in slot order): its record's slot indexes them."""
    if _SHARED is not None:
        _SHARED.text = "\n".join(labels).encode()[:7999]
        _SHARED.kernel = 1


def note_call(label: str, call: str, t: float) -> None:
    """A call from Python into a unit begins: *label* names the unit, *call* the FMI call, *t* the time (s)."""
    if _SHARED is not None:
        _SHARED.kernel = 0
        _SHARED.text = f"{label}\t{call}".encode()[:7999]
        r = _SHARED.record
        r.time, r.in_call, r.seq = t, 1, r.seq + 1


def end_call() -> None:
    if _SHARED is not None:
        _SHARED.record.in_call = 0


def _where(shared: _Shared) -> str:
    """The unit call the child was in, in words."""
    r = shared.record
    text = shared.text.decode(errors="replace")
    if shared.kernel:
        labels = text.split("\n")
        label = labels[r.slot] if 0 <= r.slot < len(labels) else f"slot {r.slot}"
        return f"{label}, in {CALLS.get(r.call, 'a call')} at t = {r.time:.6g} s"
    label, _, call = text.partition("\t")
    return f"{label}, in {call} at t = {r.time:.6g} s" if label else "no unit"


def _signal_name(sig: int) -> str:
    try:
        return signal.Signals(sig).name
    except ValueError:
        return f"signal {sig}"


def die_with_parent(parent: int) -> None:
    """In a forked child: end it (SIGKILL) when *parent* ends, as the work of a command killed from outside must
    (Linux's PR_SET_PDEATHSIG; elsewhere nothing). Without it the child would go on writing into the output folder
    and hold its lock, and the next run into the folder would be refused."""
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return
    if os.getppid() != parent:  # the parent ended before the request took effect
        os._exit(1)


def reap(pid: int, kill: bool = True) -> int:
    """Wait for a forked child (killed first unless *kill* is false) and return its wait status (0 if it was reaped
    already). A signal whose handler raises while we wait (SIGTERM, Ctrl-C) kills the child, which is reaped, and
    then goes on up."""
    interrupted, status = None, 0
    while True:
        if kill:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        try:
            status = os.waitpid(pid, 0)[1]
            break
        except ChildProcessError:
            break
        except BaseException as e:
            interrupted, kill = interrupted or e, True
    if interrupted is not None:
        raise interrupted
    return status


class ChildEnded(RuntimeError):
    """`in_child`'s child ended without its answer, outside the command's supervision (a unit crashed it, or called
    exit())."""


def fork_safe() -> bool:
    """Whether `in_child` may fork here: on Linux, with no other thread in this process (a fork copies the calling
    thread alone: a lock that another thread holds would stay held in the child)."""
    import threading

    return sys.platform.startswith("linux") and threading.active_count() == 1


def in_child(work: Callable[[], T], meanwhile: Callable[[], object],
             after: Callable[[T], object] | None = None) -> T | tuple[T, "Later"]:
    """Call *work* in a forked child while this process calls *meanwhile*; return what *work* returned, or raise
    what it raised, as if it had run here. Both travel pickled through a pipe (an exception that cannot be pickled
    comes back as a RuntimeError with its type and message). Where *meanwhile* raises, the child is killed and the
    error goes on up. Only where a fork is safe (`fork_safe`).

    *after*: more work for the child once it has answered, on what *work* returned; then the call returns (the
    value, a `Later` that gives what *after* returned when asked for), and this process goes on meanwhile.

    A child that ends without an answer was ended inside its work (a unit crashed it, or called exit()). Under
    the command's supervision this process then ends the same way, and the supervisor names the unit and its
    call from the record the child kept (it shares it); otherwise ChildEnded says how it ended.

    The child's temporary files (the units it unpacks) go to a folder of its own, removed when it ends, however it
    ends: a script that runs the car a thousand times leaves nothing in the temporary folder."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (AttributeError, OSError, ValueError):  # a closed or absent stream
            pass
    parent = os.getpid()
    # the child leaves through os._exit, which runs no exit handler (fmi.units' removes the units unpacked): its
    # temporary files in a folder that it removes, or this process after it if it was killed
    own_tmp = tempfile.mkdtemp(prefix="railcosim-child-")
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: the work, its answers through the pipe, and out at once (no exit handlers)
        try:
            os.close(read_end)
            die_with_parent(parent)  # a command killed meanwhile leaves no child holding its folder's lock
            os.environ["TMPDIR"] = tempfile.tempdir = own_tmp
            with os.fdopen(write_end, "wb") as pipe:
                done, value = _answer(work)
                _send(pipe, done, value)
                if done and after is not None:
                    _send(pipe, *_answer(lambda: after(value)))
        finally:
            shutil.rmtree(own_tmp, ignore_errors=True)
            os._exit(0)
    os.close(write_end)
    pipe = os.fdopen(read_end, "rb")
    later = Later(pid, pipe, own_tmp)
    try:
        meanwhile()
        value = later.get(last=after is None)
    except BaseException:
        later.close()
        raise
    return value if after is None else (value, later)


class Later:
    """The answers of `in_child`'s child, read when asked for (`get`); `close` ends the child where it has not."""

    def __init__(self, pid: int, pipe, own_tmp: str):
        self._pid, self._pipe, self._own_tmp = pid, pipe, own_tmp

    def get(self, last: bool = True):
        """The child's next answer (its value, or its exception raised); with *last*, the child is reaped."""
        header = self._pipe.read(8)
        data = self._pipe.read(int.from_bytes(header, "little")) if len(header) == 8 else b""
        if not data or last:
            self._pipe.close()
            status = self._reap(kill=False)
            if not data:
                _ended(status)
        done, value = pickle.loads(data)
        stop_if_ended()  # the signal that ended the command may have been lost here while the child worked
        if done:
            return value
        raise value

    def close(self) -> None:
        if not self._pipe.closed:
            self._pipe.close()
            self._reap()

    def _reap(self, kill: bool = True) -> int:
        try:
            return reap(self._pid, kill=kill)
        finally:  # what a child that was killed or crashed left of its temporary files
            shutil.rmtree(self._own_tmp, ignore_errors=True)


def _answer(work: Callable[[], object]) -> tuple[bool, object]:
    try:
        return True, work()
    except BaseException as e:
        return False, e


def _send(pipe, done: bool, value) -> None:
    """One answer, pickled, after its length; an exception that cannot be rebuilt as a RuntimeError naming it."""
    try:
        data = pickle.dumps((done, value), protocol=pickle.HIGHEST_PROTOCOL)
        if not done:
            pickle.loads(data)  # an exception class that needs other arguments than its message fails here
    except Exception:
        e = value if not done else TypeError("the work's result cannot be pickled")
        data = pickle.dumps((False, RuntimeError(f"{type(e).__name__}: {e}")))
    pipe.write(len(data).to_bytes(8, "little"))
    pipe.write(data)
    pipe.flush()


def _ended(status: int) -> None:
    """A child ended without its answer: under supervision end the same way, else say how it ended."""
    if os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        if _SHARED is not None:
            signal.signal(sig, signal.SIG_DFL)
            os.kill(os.getpid(), sig)
        raise ChildEnded(f"the work's process was ended by {_signal_name(sig)} before it answered (a unit that "
                         "crashed, or a signal from outside)")
    if _SHARED is not None:
        os._exit(os.WEXITSTATUS(status))
    raise ChildEnded(f"the work's process ended with exit code {os.WEXITSTATUS(status)} before it answered; a unit "
                     "must report an error by returning fmi2Error, not end the process")


PRIVATE_PREFIX = "railcosim-run-"
_HELD = ".held"  # in a run's private folder: locked (flock) while the run's processes live
_HOLDS: dict[str, int] = {}  # private folder -> its lock file, open while the run lasts


def lock_is_free(path: str | os.PathLike) -> bool:
    """Whether no process holds the flock on the file *path* (taken and freed at once to find out); OSError where
    the file cannot be opened."""
    import fcntl

    fd = os.open(path, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return True
    except OSError:
        return False
    finally:
        os.close(fd)  # a lock taken is freed with it


def _private_folder() -> str:
    """A run's private temporary folder, held by a lock on a file in it that the OS frees when the last of the
    run's processes ends (the command and its forked children share it), however they end. The folders of runs
    killed with SIGKILL, which nothing of theirs could remove, are removed here first: those whose lock is free."""
    import fcntl

    for entry in os.scandir(tempfile.gettempdir()):
        if not entry.name.startswith(PRIVATE_PREFIX):
            continue
        try:
            free = lock_is_free(os.path.join(entry.path, _HELD))
        except OSError:  # no lock file: a folder being made (its lock comes whole, below), or not one of ours
            continue
        if free:  # else held: a run is on
            shutil.rmtree(entry.path, ignore_errors=True)
    private = tempfile.mkdtemp(prefix=PRIVATE_PREFIX)
    # the lock file appears locked: made and locked under another name, then renamed
    held, making = os.path.join(private, _HELD), os.path.join(private, _HELD + ".new")
    fd = os.open(making, os.O_WRONLY | os.O_CREAT, 0o600)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
    except OSError:  # a file system without locks: no lock file, and a folder no later run removes
        os.close(fd)
        os.unlink(making)
        return private
    os.rename(making, held)
    _HOLDS[private] = fd  # its forked children inherit it
    return private


def run_supervised(work: Callable[[], int], command: str, out: Path | None = None,
                   call_timeout: float = DEFAULT_CALL_TIMEOUT_S) -> int:
    """Run *work* (returns an exit code) in a child process and watch it; the exit code of the command.
    *out*: the command's output folder, cleaned up after a child that died."""
    global _SHARED

    region = mmap.mmap(-1, ctypes.sizeof(_Shared))  # anonymous and shared: the child's writes are seen here
    shared = _Shared.from_buffer(region)
    private_tmp = _private_folder()
    sys.stdout.flush()
    sys.stderr.flush()
    parent = os.getpid()
    pid = os.fork()
    if pid == 0:  # the child: do the work, run the exit handlers, say it finished
        die_with_parent(parent)
        os.environ["TMPDIR"] = private_tmp
        tempfile.tempdir = private_tmp
        _SHARED = shared
        code = 1
        try:
            code = work()
        except SystemExit as e:
            code = e.code if isinstance(e.code, int) else 1
        except BaseException:  # work() reports the project's errors itself; anything else is a bug of ours
            import traceback

            traceback.print_exc()
        finally:
            if code != 0 and ended_by():  # an error that the signal caused (a failed import, say) is its end
                code = 128 + ended_by()
            try:
                import atexit

                atexit._run_exitfuncs()
                sys.stdout.flush()
                sys.stderr.flush()
            finally:
                shared.finished = 1
                os._exit(code)
    log.debug(f"the work runs in child process {pid}, watched by process {parent}")
    return _watch(pid, shared, command, out, call_timeout, private_tmp)


def _watch(pid: int, shared: _Shared, command: str, out: Path | None, call_timeout: float,
           private_tmp: str) -> int:
    def forward(signum, frame):
        shared.ended = shared.ended or signum  # seen by the child and its children at their checkpoints
        try:
            os.kill(pid, signum)
        except ProcessLookupError:
            pass

    # a terminal's Ctrl-C reaches the child itself (one process group); a TERM or HUP sent to us is passed on
    previous = {s: signal.signal(s, forward) for s in (signal.SIGTERM, signal.SIGHUP)}
    previous[signal.SIGINT] = signal.signal(signal.SIGINT, signal.SIG_IGN)
    hung = slow_end = None
    try:
        seq, since, ending_since = None, time.monotonic(), None
        while True:
            done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                break
            if shared.ended and ending_since is None:
                ending_since = time.monotonic()
            if ending_since is not None and time.monotonic() - ending_since > ENDED_GRACE_S:
                slow_end = shared.ended
                os.kill(pid, signal.SIGKILL)
                _, status = os.waitpid(pid, 0)
                break
            r = shared.record
            if not r.in_call or r.seq != seq:
                seq, since = r.seq, time.monotonic()
            elif time.monotonic() - since > call_timeout:
                hung = _where(shared)
                os.kill(pid, signal.SIGKILL)
                _, status = os.waitpid(pid, 0)
                break
            time.sleep(0.01)
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        shutil.rmtree(private_tmp, ignore_errors=True)
        if private_tmp in _HOLDS:
            os.close(_HOLDS.pop(private_tmp))
    if slow_end is not None:
        message = (f"the run was ended from outside by {_signal_name(slow_end)} and had not stopped "
                   f"{ENDED_GRACE_S:g} s later; it was killed")
    elif hung is not None:
        message = (f"{hung}: no return within {call_timeout:g} s; the run was stopped (--call-timeout sets the "
                   "bound)")
    elif os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        where = _where(shared) if shared.record.in_call else "outside any unit call"
        if sig in (signal.SIGKILL, signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
            message = f"the run was ended from outside by {_signal_name(sig)} ({where})"
        else:
            message = f"the run crashed with {_signal_name(sig)}: {where}"
    elif not shared.finished:
        where = _where(shared) if shared.record.in_call else "outside any unit call"
        message = (f"the process ended with exit code {os.WEXITSTATUS(status)} before the run finished: {where}; "
                   "a unit must report an error by returning fmi2Error, not end the process")
    else:
        return os.WEXITSTATUS(status)
    log.error(message, extra={"command": command})  # railcosim CMD: error: MESSAGE
    if out is not None:
        _clean(out, command)
    return 128 + slow_end if slow_end is not None else 1


def _clean(out: Path, command: str) -> None:
    """Remove the partial result of a child that died; the previous complete result stays."""
    from railcosim.common.results import OutputError, recover, release_lock

    try:
        notes = recover(out)
    except (OutputError, OSError):
        return
    finally:
        release_lock(out)
    for note in notes:
        log.info(note, extra={"command": command})
