"""Result directories written as a whole: checked before the run, locked, staged, swapped in with one rename.

``with ResultDir(DIR) as rd:`` (:meth:`ResultDir.open`)

1. checks the path before anything runs (:func:`check_output_path`): not empty, not the filesystem root, not a
   file, not under a file; a symbolic link or ``..`` is resolved first, so the run writes where it points;
   an existing ``DIR`` must be empty or hold a previous result and nothing else (:func:`check_replaceable`: a
   result is replaced whole, so files of the user's in ``DIR`` are refused, never deleted);
2. creates the parent and ``DIR`` itself (empty) if needed -- an existing ``DIR`` must be on its parent's
   filesystem (a mount point cannot be swapped by a rename) -- and locks ``DIR`` (``flock`` on the directory,
   held until the block ends; the kernel drops it when the process dies).  A second run into the same ``DIR``
   gets :class:`OutputBusy` naming the process that holds it;
3. removes what killed runs into ``DIR`` left next to it (hidden ``.DIR.<pid>-XXXXXXXX.tmp`` staging
   directories; and restores a previous result parked as ``.DIR.<pid>-XXXXXXXX.old`` when ``DIR`` is missing), so
   nothing accumulates however often runs are killed;
4. creates the staging directory ``rd.staging`` (in the same parent, so the final rename cannot cross
   filesystems) -- a read-only or full filesystem fails here, before the simulation, as :class:`OutputError`.

The caller writes every file into ``rd.staging`` and calls :meth:`ResultDir.commit`, which lists them in
``RESULT_MARKER`` (how the next run knows the directory holds a result and which entries are its) and swaps the staging
directory with ``DIR`` (or another target, e.g. ``DIR.failed``) in **one** ``renameat2(RENAME_EXCHANGE)``
(Linux; elsewhere, or where the filesystem refuses it: two renames, a crash between them parks the previous
result as ``.DIR.*.old``, restored by step 3) and then deletes the old contents.  A process killed at any
moment leaves ``DIR`` holding either the complete previous result or the complete new one, never a mix.  Leaving
the block without a commit removes the staging directory (and ``DIR`` and the parents this run created, when
they are still empty).
"""

from __future__ import annotations

import ctypes
import errno
import os
import re
import shutil
import tempfile
from pathlib import Path

try:
    import fcntl
except ImportError:  # not POSIX: no locking
    fcntl = None

__all__ = ["OutputError", "OutputBusy", "RESULT_MARKER", "check_output_path", "check_file_path", "check_replaceable",
           "is_result", "ResultDir", "swap_in"]

RESULT_MARKER = ".cosim-result"
"""The file in every committed result directory that lists the result's entries, one name per line."""


class OutputError(ValueError):
    """The output directory cannot be used; a one-line message naming the path and the cause."""


class OutputBusy(OutputError):
    """Another run is writing into the same output directory."""


def check_output_path(path: str | os.PathLike, what: str = "--out") -> Path:
    """``path`` as a Path; OutputError when it is empty, the filesystem root, a file, or lies under a file."""
    text = os.fspath(path)
    if not str(text).strip():
        raise OutputError(f"{what}: empty path; give the directory to write the results into")
    p = Path(text)
    if not Path(os.path.realpath(p)).name:
        raise OutputError(f"{what} {p}: is the filesystem root; give a directory to write the results into")
    if p.exists() and not p.is_dir():
        raise OutputError(f"{what} {p}: is a file, not a directory")
    for parent in p.absolute().parents:
        if parent.exists():
            if not parent.is_dir():
                raise OutputError(f"{what} {p}: {parent} is a file, not a directory")
            break
    return p


def check_file_path(path: str | os.PathLike, what: str, make_parents: bool = False) -> Path:
    """``path`` of a file to be written, as a Path; OutputError naming ``what`` (the option) when
    it is empty or a directory, or when its directory is missing (``make_parents``: when it lies under a file) or
    not writable.  Checked before any work, so that a bad path costs nothing."""
    text = os.fspath(path)
    if not str(text).strip():
        raise OutputError(f"{what}: empty path; give the file to write")
    p = Path(text)
    if p.is_dir():
        raise OutputError(f"{what} {p}: is a directory; give a file name in it, e.g. {p / 'out.png'}")
    parent = p.absolute().parent
    if make_parents:  # the nearest that exists (the root does)
        parent = next(d for d in p.absolute().parents if d.exists())
    if not parent.exists():
        raise OutputError(f"{what} {p}: the directory {parent} does not exist")
    if not parent.is_dir():
        raise OutputError(f"{what} {p}: {parent} is a file, not a directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"{what} {p}: cannot write in {parent}")
    return p


def _result_entries(path: Path) -> set[str] | None:
    """The entries a committed result in ``path`` lists in its RESULT_MARKER; None without one."""
    try:
        return set((path / RESULT_MARKER).read_text(encoding="utf-8").splitlines()) | {RESULT_MARKER}
    except (OSError, UnicodeDecodeError):
        return None


def is_result(path: str | os.PathLike) -> bool:
    """``path`` is a directory that holds a committed result (its RESULT_MARKER), whatever else it holds."""
    return Path(path).is_dir() and _result_entries(Path(path)) is not None


def check_replaceable(path: str | os.PathLike, what: str = "--out") -> None:
    """OutputError unless ``path`` is missing, an empty directory, or a directory that holds a committed result and
    nothing else: the entries of the user's that a replacement would delete are named, and nothing is deleted."""
    p = Path(path)
    if p.is_symlink() or (p.exists() and not p.is_dir()):
        raise OutputError(f"{what} {p}: is a file, not a result directory; a run would replace it")
    if not p.exists():
        return
    try:
        entries = sorted(e.name for e in p.iterdir())
    except OSError as e:
        raise OutputError(f"{what} {p}: cannot be read: {e.strerror or e}") from None
    ours = _result_entries(p) or set()
    foreign = [e for e in entries if e not in ours]
    if foreign:
        shown = ", ".join(foreign[:5]) + (f" and {len(foreign) - 5} more" if len(foreign) > 5 else "")
        raise OutputError(f"{what} {p}: holds {len(foreign)} entr{'y' if len(foreign) == 1 else 'ies'} that no run "
                          f"wrote ({shown}); a result replaces its whole directory, so give a new or empty "
                          f"directory, or move them")


def _remove(path: Path) -> None:
    if path.is_symlink() or path.is_file():
        path.unlink(missing_ok=True)
    else:
        shutil.rmtree(path, ignore_errors=True)


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically (Linux renameat2); False where the system or filesystem cannot."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def swap_in(staging: Path, target: Path, aside: Path) -> None:
    """Make the directory ``staging`` appear at ``target`` in one step; remove what ``target`` held.

    ``aside`` is where the old ``target`` is parked by the two-rename fallback (see the module docstring).
    """
    if not target.exists() and not target.is_symlink():
        os.rename(staging, target)
        return
    if target.is_dir() and not target.is_symlink() and not any(target.iterdir()):
        os.rename(staging, target)  # replaces an empty directory atomically
        return
    if _exchange(staging, target):
        _remove(staging)  # now the old contents
        return
    os.rename(target, aside)
    os.rename(staging, target)
    _remove(aside)


class ResultDir:
    """One run's output directory (see the module docstring).

    Args:
        path: the directory (``--out``).
        what: how the messages call it.
    """

    def __init__(self, path: str | os.PathLike, what: str = "--out"):
        self.what = what
        self.path = Path(os.path.realpath(check_output_path(path, what)))  # a link's target; no "..", absolute
        self.staging: Path | None = None
        self._fd: int | None = None
        self._created: list[Path] = []  # the directories this run created (DIR and missing parents), deepest first

    # -- names -----------------------------------------------------------------
    @property
    def _parent(self) -> Path:
        return self.path.absolute().parent

    def _leftover(self, suffix: str) -> re.Pattern:
        return re.compile(rf"^\.{re.escape(self.path.name)}\.(\d+)-[a-z0-9_]{{8}}\.{suffix}$")

    def _leftovers(self, suffix: str) -> list[Path]:
        pattern = self._leftover(suffix)
        try:
            return sorted((p for p in self._parent.iterdir() if pattern.match(p.name)),
                          key=lambda p: p.stat().st_mtime if p.exists() else 0.0)
        except OSError:
            return []

    def _fail(self, problem: str, exc: OSError | None = None) -> OutputError:
        cause = f": {exc.strerror or exc}" if exc is not None else ""
        return OutputError(f"{self.what} {self.path}: {problem}{cause}")

    # -- opening -----------------------------------------------------------------
    def open(self) -> "ResultDir":
        """Check, create, lock, clean up and stage (see the module docstring); OutputError when it cannot."""
        path = self.path.absolute()
        missing = [d for d in (path, *path.parents) if not d.exists()]
        try:
            self._parent.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise self._fail(f"cannot create {self._parent}", e) from None
        self._created = [d for d in missing if d != path]
        if not path.exists():
            for parked in reversed(self._leftovers("old")):  # a previous result parked by a killed commit
                try:
                    os.rename(parked, path)
                    break
                except OSError:
                    continue
        try:
            path.mkdir()
            self._created.insert(0, path)
        except FileExistsError:
            if path.stat().st_dev != self._parent.stat().st_dev:
                raise self._fail("is a mount point (another filesystem than its parent); a result directory is "
                                 "swapped in by a rename, which cannot cross filesystems: use a directory inside "
                                 "it") from None
        except OSError as e:
            raise self._fail("cannot create the directory", e) from None
        try:
            self._lock(path)
            check_replaceable(path, self.what)
            for stale in (*self._leftovers("tmp"), *self._leftovers("old")):
                _remove(stale)
            try:
                self.staging = Path(tempfile.mkdtemp(prefix=f".{path.name}.{os.getpid()}-", suffix=".tmp",
                                                     dir=self._parent))
            except OSError as e:
                raise self._fail(f"cannot write in {self._parent}", e) from None
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(self.staging, 0o777 & ~umask)  # mkdtemp makes it 0700; a result directory is an ordinary one
        except BaseException:
            self.close()
            raise
        return self

    def _lock(self, path: Path) -> None:
        if fcntl is None:
            return
        for _ in range(10):
            fd = os.open(path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                os.close(fd)
                holders = sorted({self._leftover("tmp").match(p.name).group(1) for p in self._leftovers("tmp")})
                who = f" (process {', '.join(holders)})" if holders else ""
                raise OutputBusy(f"{self.what} {self.path}: another run is writing there{who}; wait for it to "
                                 "finish or choose another directory") from None
            try:
                same = os.fstat(fd).st_ino == os.stat(path).st_ino
            except OSError:
                same = False
            if same:
                self._fd = fd
                return
            os.close(fd)  # swapped by a run that just finished: lock the new directory
        raise self._fail("the directory keeps being replaced; is another run writing there?")

    # -- committing ------------------------------------------------------------
    def commit(self, target: str | os.PathLike | None = None) -> Path:
        """Swap the staging directory in at ``target`` (default: the directory itself); returns where it went."""
        if self.staging is None:
            raise RuntimeError("commit() without open(), or twice")
        target = Path(target) if target is not None else self.path
        entries = sorted(e.name for e in self.staging.iterdir() if e.name != RESULT_MARKER)
        (self.staging / RESULT_MARKER).write_text("".join(f"{e}\n" for e in entries), encoding="utf-8")
        aside = self.staging.with_name(self.staging.name[:-len(".tmp")] + ".old")
        swap_in(self.staging, target.absolute(), aside)
        self.staging = None
        return target

    def close(self) -> None:
        """Remove an uncommitted staging directory, and the directories this run created (DIR, its missing
        parents) that are still empty; release the lock."""
        if self.staging is not None:
            _remove(self.staging)
            self.staging = None
        for d in self._created:  # deepest first
            try:
                d.rmdir()  # only if still empty
            except OSError:
                break
        self._created = []
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> "ResultDir":
        return self.open()

    def __exit__(self, *exc) -> None:
        self.close()
