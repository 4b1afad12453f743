"""The run directory: safe writes, the lock of a run in progress, and the checks made before any
work (see ``results`` for what a run directory holds).

- ``atomic_write``: a fresh temporary file in the directory, moved into place: a symlink planted
  at a file's name is replaced, never followed, and a reader never sees a part of a file; a run
  directory that is itself a symlink is refused.
- ``RunLock(DIR)`` is held by a run from its start to its end; a second run into the same
  directory is refused with "in use by PID ...".
- ``check_output_dir`` refuses a non-empty directory unless ``--force`` (which replaces exactly
  ``FORCE_REPLACES``) or ``--resume``, and writes a probe file before the search.
- ``safe_run_name`` and ``check_outside_run_files`` keep default paths and ``show --html`` from
  escaping or overwriting a run.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import secrets
import socket
import tempfile
from pathlib import Path
from typing import Any

from .exceptions import UnderactuatedError

try:  # serialises taking and breaking a RunLock between processes (POSIX)
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None  # type: ignore[assignment]


RESULT_FILES = (
    "result.json",
    "trajectory.npz",
    "trajectory.csv",
    "robot.urdf",
    "ga_history.png",
    "joints.png",
    "motion.png",
    "psc_timeline.png",
)


#: The GA checkpoint of a run in progress (``checkpoint.json``; ``checkpoint.pkl`` of older runs).
CHECKPOINT_FILES = ("checkpoint.json", "checkpoint.pkl")


#: The self-contained animation ``run --html`` writes beside the result (``save_result(html=True)``);
#: ``show --html`` may write it too, so it is the one result file that is not protected.
VIEW_FILES = ("animation.html",)


#: Exactly the files ``--force`` (``force=True``) may replace or remove; nothing else is touched.
FORCE_REPLACES = RESULT_FILES + VIEW_FILES + CHECKPOINT_FILES


#: The lock file of a run in progress (``RunLock``).
LOCK_FILE = ".lock"


#: The files of a polished directory (``oc.save_polished``); ``polish.json`` is written last.
POLISH_FILES = (
    "polish.json",
    "trajectory.npz",
    "trajectory.csv",
    "robot.urdf",
    "polish_joints.png",
    "polish_motion.png",
    "animation.html",
)


#: ``force`` in words, for error and help messages.
FORCE_TEXT = f"--force replaces exactly {', '.join(FORCE_REPLACES)} and leaves every other file alone"


def atomic_write(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a fresh temporary file in the same folder, moved into
    place: a reader sees the old file or the new one, never a part, and a symlink at ``path`` is
    replaced, not followed. The file gets the mode a plain ``open`` would give it (0666 less the
    umask: 0644 under the usual 022), not ``mkstemp``'s private 0600."""
    path = Path(path)
    tmp = _stage(path, data)
    try:
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return path


def _stage(path: Path, data: bytes) -> str:
    """``data`` in a fresh temporary file beside ``path`` (fsynced, the mode of a plain ``open``):
    its name, for ``os.replace`` into ``path``; nothing is left behind on failure."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return tmp


def _umask() -> int:
    """The process's umask, read without changing it where Linux says it (``/proc``), else by
    setting and restoring it."""
    with contextlib.suppress(OSError, ValueError):  # not Linux, or a kernel before 4.7: set and restore
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


_SAFE_NAME = re.compile(r"[A-Za-z0-9._-]+")


def safe_run_name(name: str) -> str:
    """``name`` if it can name a run directory (``runs/{name}-seed{seed}``) without leaving it:
    only the characters ``[A-Za-z0-9._-]``, not starting with ``.``; else ``UnderactuatedError``."""
    if not isinstance(name, str) or not _SAFE_NAME.fullmatch(name) or name.startswith("."):
        raise UnderactuatedError(
            f"scenario name {name!r} cannot name a run directory: use only the characters [A-Za-z0-9._-], "
            "not starting with '.' (or give --out)"
        )
    return name


def os_reason(exc: OSError) -> str:
    """The OS's words for ``exc`` (e.g. "Permission denied")."""
    return exc.strerror or type(exc).__name__


def refuse_symlink(out: Path, what: str = "run directory") -> None:
    """Refuse ``out`` if it is a symbolic link (``what`` names it in the message): it would be
    followed, and its target written."""
    if out.is_symlink():
        real = "real directory" if what.endswith(("directory", "folder")) else "real file or none"
        raise UnderactuatedError(
            f"{what} {str(out)!r} is a symbolic link (to {os.readlink(out)!r}); it must be a {real}: "
            "give its real path, or remove the link"
        )


def check_marker(out: Path, marker: str, force: bool) -> Path:
    """Before a directory's files are rendered: refuse a symlink or a file at ``out``, and an
    existing ``out/marker`` unless ``force``. Return the marker's path."""
    refuse_symlink(out)
    if out.exists() and not out.is_dir():
        raise UnderactuatedError(f"output path {str(out)!r} exists and is not a directory")
    path = out / marker
    if (path.exists() or path.is_symlink()) and not force:
        raise UnderactuatedError(f"{path} exists; pass force=True (--force) to replace it")
    return path


def write_marked(out: Path, marker: str, doc: bytes, files: dict[str, bytes], owned: tuple[str, ...]) -> Path:
    """Write rendered ``files`` into ``out``, ``marker`` last, so that a failure leaves the old
    directory as it was.

    The order:

    1. every file, the marker too, is written under a temporary name beside its own
       (``.NAME.XXXX.tmp``, fsynced); a name held by a real directory is refused. If any write
       fails (a full disk, no permission), the temporary files are removed and
       ``UnderactuatedError`` names the file and the OS's reason: nothing old was touched, the
       old marker is still there.
    2. only then the old ``out/marker`` is removed (from here until step 4 the directory is not
       complete: a reader never sees the old marker beside new files);
    3. the temporary files are renamed over their names (a symlink there is replaced, never
       followed), the files of ``owned`` that ``files`` does not have (another run's) removed;
    4. the marker's temporary file is renamed over ``marker`` (the commit); fsync between steps.
    """
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UnderactuatedError(f"cannot create {str(out)!r}: {os_reason(exc)}; nothing was written") from exc
    path = out / marker
    staged: list[tuple[str, Path]] = []
    try:
        for name, data in [*files.items(), (marker, doc)]:
            target = out / name
            if target.is_dir() and not target.is_symlink():  # os.replace could not put a file there
                raise _NotWritten(target, IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), str(target)))
            try:
                staged.append((_stage(target, data), target))
            except OSError as exc:
                raise _NotWritten(target, exc) from exc
        for name in owned:  # the old files to remove must be removable: a real directory is not
            target = out / name
            if name != marker and name not in files and target.is_dir() and not target.is_symlink():
                raise _NotWritten(target, IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), str(target)))
    except _NotWritten as exc:
        for tmp, _ in staged:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        raise UnderactuatedError(
            f"cannot write {exc.target}: {os_reason(exc.error)}; nothing was replaced ({out} is as it was): free "
            "space or fix that path, then save again"
        ) from exc.error
    if path.exists() or path.is_symlink():
        os.unlink(path)
        fsync_dir(out)
    marked = staged.pop()
    try:
        for tmp, target in staged:
            os.replace(tmp, target)
    except OSError as exc:
        for tmp, _ in [*staged, marked]:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        raise UnderactuatedError(
            f"cannot move the new {exc.filename2 or exc.filename} into place: {os_reason(exc)}; {out} is "
            f"incomplete (no {marker}): save again"
        ) from exc
    for name in owned:
        if name != marker and name not in files and ((out / name).is_symlink() or (out / name).exists()):
            os.unlink(out / name)
    fsync_dir(out)
    os.replace(*marked)
    fsync_dir(out)
    return out


class _NotWritten(Exception):
    def __init__(self, target: Path, error: OSError):
        super().__init__(str(target))
        self.target, self.error = target, error


def check_output_dir(out: str | Path, force: bool = False, resume: bool = False) -> Path:
    """Check the run directory ``out`` before any work: refuse a symlink, a file, or a
    non-empty directory unless ``force`` (``FORCE_TEXT``) or ``resume``; then create it and
    write and remove a probe file (``atomic_write``), so that a directory that cannot be
    created or written is reported now, not after the search. Return the path."""
    out = Path(out)
    refuse_symlink(out)
    if out.exists() and not out.is_dir():
        raise UnderactuatedError(f"output path {str(out)!r} exists and is not a directory")
    if out.is_dir() and not (force or resume):
        try:
            present = sorted(p.name for p in out.iterdir() if p.name != LOCK_FILE)
        except OSError as exc:
            raise UnderactuatedError(f"cannot read output directory {str(out)!r}: {os_reason(exc)}") from exc
        if present:
            raise UnderactuatedError(
                f"output directory {str(out)!r} exists and is not empty; pass --force to write into it "
                f"({FORCE_TEXT}) or --resume to continue a run"
            )
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UnderactuatedError(f"cannot create output directory {str(out)!r}: {os_reason(exc)}") from exc
    probe = out / f".write-probe.{os.getpid()}.{secrets.token_hex(4)}"
    try:
        atomic_write(probe, b"probe\n")
        probe.unlink()
    except OSError as exc:
        with contextlib.suppress(OSError):
            probe.unlink()
        raise UnderactuatedError(f"cannot write into output directory {str(out)!r}: {os_reason(exc)}") from exc
    return out


# ---------------------------------------------------------------------------------- RunLock
def _pid_alive(pid: int) -> bool:
    """Whether process ``pid`` exists on this host (a zombie counts as finished)."""
    if pid <= 0:
        return False
    if os.name == "nt":  # pragma: no cover - os.kill(pid, 0) would terminate it there
        return True
    try:
        os.kill(pid, 0)
    except (OverflowError, ValueError):
        return False
    except OSError as exc:  # PermissionError: it exists, under another user
        if not isinstance(exc, PermissionError):
            return False
    with contextlib.suppress(OSError, IndexError):
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        if state in ("Z", "X"):
            return False
    return True


def _read_lock(path: Path) -> dict[str, Any] | None:
    """The holder ``{"pid", "host", "token"}`` of a lock file, or None if it is unreadable."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    except OSError:
        return None
    try:
        raw = os.read(fd, 4096)
    except OSError:
        return None
    finally:
        os.close(fd)
    try:
        holder = json.loads(raw.decode())
    except ValueError:
        return None
    if (
        not isinstance(holder, dict)
        or type(holder.get("pid")) is not int
        or not isinstance(holder.get("host"), str)
        or not isinstance(holder.get("token"), str)
    ):
        return None
    return holder


@contextlib.contextmanager
def _directory_mutex(out: Path):
    """Hold an exclusive ``flock`` on the directory ``out`` itself while a lock is taken,
    broken or released (no extra file); without ``flock`` (Windows, some network file
    systems) nothing is held."""
    fd = None
    if fcntl is not None:
        try:
            fd = os.open(out, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
            fcntl.flock(fd, fcntl.LOCK_EX)
        except OSError:
            if fd is not None:
                os.close(fd)
            fd = None
    try:
        yield
    finally:
        if fd is not None:
            os.close(fd)  # releases the flock


class RunLock:
    """``with RunLock(out): ...`` holds the run directory ``out`` for one run.

    Taking it creates ``out/.lock`` exclusively (``O_CREAT | O_EXCL``) with this process's PID and
    host name (JSON). A lock held by a live process (on another host: any lock) is refused with
    ``UnderactuatedError("run directory ... is in use by PID ...")``; a lock whose PID no longer
    exists on this host (or that its writer left empty) is stale and taken over silently. The lock
    is removed on exit, also when the body raises. Taking, breaking and removing a lock are
    serialised between processes with a ``flock`` on the directory. ``save_result`` does not take
    the lock: the caller holds it around the whole run (search, checkpoints and results).
    """

    def __init__(self, out: str | Path):
        self.out = Path(out)
        self.path = self.out / LOCK_FILE
        self._token: str | None = None

    @property
    def held(self) -> bool:
        return self._token is not None

    def __enter__(self) -> RunLock:
        self.acquire()
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.release()

    def _refusal(self, holder: dict[str, Any]) -> UnderactuatedError:
        host = holder["host"]
        where = "" if host == socket.gethostname() else f" on host {host!r}"
        return UnderactuatedError(
            f"run directory {self.out} is in use by PID {holder['pid']}{where} (lock {self.path}); wait until that "
            f"run ends or choose another --out (delete {self.path} only if no run uses the directory)"
        )

    def acquire(self) -> RunLock:
        """Take the lock (see the class doc); create ``out`` if needed."""
        if self._token is not None:
            raise UnderactuatedError(f"the lock {self.path} is already held by this RunLock")
        refuse_symlink(self.out)
        try:
            self.out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise UnderactuatedError(f"cannot create run directory {str(self.out)!r}: {os_reason(exc)}") from exc
        token = secrets.token_hex(8)
        here = socket.gethostname()
        body = (json.dumps({"pid": os.getpid(), "host": here, "token": token}) + "\n").encode()
        flags = os.O_CREAT | os.O_EXCL | os.O_WRONLY | getattr(os, "O_NOFOLLOW", 0)
        with _directory_mutex(self.out):
            for _ in range(3):
                try:
                    fd = os.open(self.path, flags, 0o644)
                except FileExistsError:
                    holder = _read_lock(self.path)
                    if holder is not None and (holder["host"] != here or _pid_alive(holder["pid"])):
                        raise self._refusal(holder) from None
                    # stale: its process is gone, or (under the mutex) its writer died before writing it
                    with contextlib.suppress(FileNotFoundError):
                        os.unlink(self.path)
                    continue
                except OSError as exc:
                    raise UnderactuatedError(f"cannot create the lock {self.path}: {os_reason(exc)}") from exc
                try:
                    os.write(fd, body)
                    os.fsync(fd)
                except OSError as exc:
                    os.close(fd)
                    with contextlib.suppress(OSError):
                        os.unlink(self.path)
                    raise UnderactuatedError(f"cannot write the lock {self.path}: {os_reason(exc)}") from exc
                os.close(fd)
                self._token = token
                return self
        raise UnderactuatedError(f"could not take the lock {self.path}: it keeps reappearing")

    def release(self) -> None:
        """Remove the lock if this RunLock holds it (never someone else's); never raises."""
        if self._token is None:
            return
        token, self._token = self._token, None
        with contextlib.suppress(OSError), _directory_mutex(self.out):
            holder = _read_lock(self.path)
            if holder is not None and holder["token"] == token:
                os.unlink(self.path)


# ------------------------------------------------------------------------------------ save
def fsync_dir(out: Path) -> None:
    """Make the renames and removals in ``out`` so far durable (where the OS allows it)."""
    with contextlib.suppress(OSError, AttributeError):
        fd = os.open(out, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def check_outside_run_files(run_dir: str | Path, path: str | Path) -> Path:
    """``path`` if writing it cannot replace a file of the run directory ``run_dir``
    (``FORCE_REPLACES`` but ``VIEW_FILES``, and the lock), also through a symlink or a hard
    link; else ``UnderactuatedError``."""
    path = Path(path)
    target = path.resolve()
    base = Path(run_dir).resolve()
    protected = [name for name in FORCE_REPLACES if name not in VIEW_FILES]
    for name in (*protected, LOCK_FILE):
        own = base / name
        same = target == own
        if not same and path.exists() and own.exists():
            with contextlib.suppress(OSError):
                same = os.path.samefile(path, own)
        if same:
            raise UnderactuatedError(
                f"{str(path)!r} is the run directory's own {name}: writing it would destroy the run; "
                f"give a file outside {', '.join(protected)} (e.g. {base / VIEW_FILES[0]})"
            )
    return path


def _own_files(folder: Path) -> list[str]:
    """The names of the files ``folder`` holds as a run's (``result.json``, a checkpoint or a lock
    present: ``FORCE_REPLACES`` but ``VIEW_FILES``) or a polish's (``polish.json`` present:
    ``POLISH_FILES`` but ``VIEW_FILES``), with the lock; none for any other folder."""

    def there(name: str) -> bool:
        return (folder / name).exists() or (folder / name).is_symlink()

    names: list[str] = []
    if any(there(name) for name in ("result.json", *CHECKPOINT_FILES, LOCK_FILE)):
        names += [name for name in FORCE_REPLACES if name not in VIEW_FILES]
    if there(POLISH_FILES[0]):
        names += [name for name in POLISH_FILES if name not in VIEW_FILES]
    return [*dict.fromkeys(names), LOCK_FILE] if names else []


def check_not_run_file(path: str | Path, what: str = "output file") -> Path:
    """``path`` if it is not one of the own files (``_own_files``) of a run or polished directory,
    neither by its name nor by where a symlink there points; else ``UnderactuatedError``. Any
    folder's, not only the one being shown: ``show A --html B/result.json`` is refused too."""
    path = Path(path)
    here = path.parent.resolve() / path.name
    for candidate in dict.fromkeys((here, path.resolve())):
        if candidate.name in _own_files(candidate.parent):
            kind = "polished" if (candidate.parent / POLISH_FILES[0]).exists() else "run"
            raise UnderactuatedError(
                f"{what} {str(path)!r} is {candidate} of the {kind} directory {str(candidate.parent)!r}: writing it "
                f"would destroy that {kind}; give a file outside it (e.g. {candidate.parent / VIEW_FILES[0]} or a "
                "path in another folder)"
            )
    return path


def check_polish_out(out: str | Path, run_dir: str | Path | None = None) -> Path:
    """The output folder ``out`` of a polish, if writing ``POLISH_FILES`` there cannot destroy a
    run: refuse a symlink, the run directory ``run_dir`` itself, and any folder that holds a run's
    ``result.json`` or checkpoint (its ``trajectory.npz``, ``trajectory.csv`` and ``robot.urdf``
    would be replaced); else ``UnderactuatedError``."""
    out = Path(out)
    refuse_symlink(out, "polish output folder")
    if run_dir is not None and out.resolve() == Path(run_dir).resolve():
        raise UnderactuatedError(
            f"polish output folder {str(out)!r} is the run directory itself: its trajectory.npz, trajectory.csv "
            f"and robot.urdf would replace the run's; leave --out out (the default is {Path(run_dir) / 'polished'}) "
            "or give a folder of its own"
        )
    held = [name for name in ("result.json", *CHECKPOINT_FILES) if (out / name).exists() or (out / name).is_symlink()]
    if held:
        raise UnderactuatedError(
            f"polish output folder {str(out)!r} holds a run ({held[0]}): writing the polish there would replace "
            "its trajectory.npz, trajectory.csv and robot.urdf; give a folder of its own (the default is "
            "RUN/polished)"
        )
    return out
