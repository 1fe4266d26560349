"""Output files, written all or nothing: every file of a command lands, or none does.

:func:`check_targets` refuses, before any work, outputs that cannot be written: a folder
that is missing, is a file or is not writable (a file is made and removed there to be sure),
a name too long for the file system, a target that is a directory (or, for a folder output,
a file), two outputs on the same path, or an output on the program being read.

A :class:`Staging` writes each output to a temporary file (or folder) beside its target,
flushed to disk, and :meth:`Staging.commit` renames them all over their targets once every
one is written. A failure before the commit (of the writing, or of making the contents)
removes every temporary file and every (empty) folder the staging made, and leaves the
targets as they were.
"""

from __future__ import annotations

import os
import shutil
import stat
import tempfile
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO, Literal

from ..errors import InputError, InputProblem

#: Characters written at a time by :meth:`Staging.text` (progress is reported per chunk).
WRITE_CHUNK = 1 << 22
#: Bytes of the target's name kept in its temporary file's name (which must fit the file
#: system's limit on names too).
TEMPORARY_NAME = 64
#: What a command is told to do about an output it cannot write.
CHOOSE_ANOTHER = "choose another output path"


@dataclass(frozen=True)
class Target:
    """One output of a command.

    Attributes:
        option: The option that names it (``-o``, ``--plot``, ...), for the messages.
        path: Where it goes.
        kind: ``file`` (made or replaced), ``folder`` (figures go into it; made with its
            parents if missing) or ``new folder`` (made whole; it must not exist, e.g. a bag).
    """

    option: str
    path: Path
    kind: Literal["file", "folder", "new folder"] = "file"


def _folder(path: Path) -> Path:
    return path.parent if str(path.parent) else Path(".")


def _exists(path: Path) -> bool:
    """Whether ``path`` exists (False for a path the system cannot even look up, e.g. too long)."""
    try:
        os.stat(path)
    except (OSError, ValueError):
        return False
    return True


def _is_dir(path: Path) -> bool:
    try:
        return stat.S_ISDIR(os.stat(path).st_mode)
    except (OSError, ValueError):
        return False


def _nearest_existing(path: Path) -> Path:
    """``path`` or the nearest of its parents that exists (a missing folder is made from there)."""
    probe = path
    while not _exists(probe) and probe != probe.parent:
        probe = probe.parent
    return probe


def _name_too_long(folder: Path, name: str) -> int | None:
    """The file system's limit on names [bytes] when ``name`` exceeds it, else None."""
    try:
        limit = os.pathconf(folder, "PC_NAME_MAX")
    except (OSError, ValueError, AttributeError):
        limit = 255
    return limit if len(os.fsencode(name)) > limit else None


def _unwritable(folder: Path) -> str | None:
    """Why no file can be made in the existing ``folder``, else None (one is made and removed)."""
    if not _is_dir(folder):
        return f"'{folder}' is not a folder"
    if not os.access(folder, os.W_OK):
        return f"folder '{folder}' is not writable"
    try:
        fd, probe = tempfile.mkstemp(prefix=".cobotplan-probe.", suffix=".tmp", dir=folder)
    except OSError as exc:
        return f"no file can be made in folder '{folder}': {exc.strerror or exc}"
    os.close(fd)
    os.unlink(probe)
    return None


def _why(target: Target) -> str | None:
    path = target.path
    if str(path) == "-":
        return "only plan -o writes to standard output ('-'); give a file (its absolute path for one named '-')"
    if target.kind == "folder":
        if _exists(path) and not _is_dir(path):
            return f"'{path}' exists and is not a folder (give a folder for the figures)"
        existing = _nearest_existing(path)
        if not _is_dir(existing):
            return f"'{existing}' is not a folder"
        for part in path.relative_to(existing).parts if existing != path else ():
            if (limit := _name_too_long(existing, part)) is not None:
                return f"the name '{part[:40]}...' is longer than the {limit} bytes a name may have here"
        return _unwritable(existing)
    folder = _folder(path)
    existing = _nearest_existing(folder)
    if existing != folder:
        return f"'{existing}' is not a folder" if not _is_dir(existing) else f"folder '{folder}' does not exist"
    if (limit := _name_too_long(folder, path.name)) is not None:
        return f"its name is longer than the {limit} bytes a name may have here"
    if target.kind == "new folder" and os.path.lexists(path):
        return f"'{path}' exists (give a new folder)"
    if target.kind == "file" and _is_dir(path):
        return "it is a directory"
    return _unwritable(folder)


def _same(a: Path, b: Path) -> bool:
    try:
        return _exists(a) and _exists(b) and os.path.samefile(a, b)
    except OSError:
        return False


def check_targets(targets: Sequence[Target], inputs: Sequence[Path] = ()) -> None:
    """Refuse, before any work, outputs that cannot be written (module docstring).

    Raises:
        InputError: at the first target that cannot be written, with why and what to do.
    """
    seen: list[tuple[Target, Path]] = []
    for target in targets:
        why = _why(target)
        resolved = Path(os.path.abspath(target.path)).resolve()
        if why is None:
            for source in inputs:
                if resolved == Path(os.path.abspath(source)).resolve() or _same(target.path, Path(source)):
                    why = f"it is the program being read, which {target.option} would replace"
        for other, where in seen if why is None else ():
            if where == resolved or _same(target.path, other.path):
                why = f"{other.option} writes it too (give each output its own path)"
            elif target.kind == "new folder" and where.is_relative_to(resolved):
                why = f"{other.option} writes into it"
            elif other.kind == "new folder" and resolved.is_relative_to(where):
                why = f"it is inside the folder {other.option} makes"
            if why is not None:
                break
        if why is not None:
            raise InputError([InputProblem(target.path, 0, 0, "", f"cannot write the output: {why}",
                                           CHOOSE_ANOTHER)])
        seen.append((target, resolved))


def _umask() -> int:
    """The process umask, read without changing it where Linux tells it (/proc)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _short(name: str) -> str:
    """The first :data:`TEMPORARY_NAME` bytes of a name (whole characters), for a temporary's name."""
    return os.fsencode(name)[:TEMPORARY_NAME].decode("utf-8", "ignore") or "output"


def _remove(path: Path) -> None:
    try:
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        else:
            path.unlink()
    except FileNotFoundError:
        pass


class Staging:
    """A command's outputs, staged beside their targets and renamed over them together.

    Use as a context manager: leaving it without :meth:`commit` (an exception) discards
    everything staged, and removes the folders :meth:`folder` made (those left empty).
    """

    def __init__(self) -> None:
        self._staged: list[tuple[Path, Path, Path | None]] = []  # (temporary, target, folder to remove)
        self._made: list[Path] = []  # folders made, in the order made
        self._committed = False
        #: The target being staged or renamed (for a message when that fails), or None.
        self.writing: Path | None = None

    def __enter__(self) -> Staging:
        return self

    def __exit__(self, *exc) -> None:
        if not self._committed:
            self.discard()

    def folder(self, path: Path) -> Path:
        """Make the folder ``path`` (with its missing parents) for files staged into it."""
        path = Path(path)
        self.writing = path
        missing = []
        probe = path
        while not probe.exists():
            missing.append(probe)
            probe = probe.parent
        path.mkdir(parents=True, exist_ok=True)
        self._made.extend(reversed(missing))  # outermost first
        return path

    def _temporary(self, path: Path, suffix: str = ".tmp") -> tuple[int, str]:
        self.writing = path
        return tempfile.mkstemp(prefix=f".{_short(path.name)}.", suffix=suffix, dir=_folder(path))

    def binary(self, path: Path, write: Callable[[BinaryIO], None]) -> None:
        """Stage the file ``path`` whose bytes ``write(handle)`` writes."""
        path = Path(path)
        fd, tmp = self._temporary(path)
        self._staged.append((Path(tmp), path, None))
        with os.fdopen(fd, "wb") as handle:
            os.fchmod(handle.fileno(), 0o666 & ~_umask())  # mkstemp makes 0600; honour the umask
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())

    def text(self, path: Path, text: str | Iterable[str], progress=None, total: int | None = None) -> None:
        """Stage the UTF-8 file ``path``: a string, or its pieces as they are made.

        ``progress(done, total)`` is called per piece written: characters of a string, pieces
        of an iterable (``total`` of them, when given).
        """
        size: int | None
        count: list[int] | None  # characters written after each piece
        if isinstance(text, str):
            pieces: Iterable[str] = (text[a:a + WRITE_CHUNK] for a in range(0, len(text), WRITE_CHUNK))
            size = len(text)
            count = [min(a + WRITE_CHUNK, size) for a in range(0, size, WRITE_CHUNK)]
        else:
            pieces, size, count = text, total, None
        path = Path(path)
        fd, tmp = self._temporary(path)
        self._staged.append((Path(tmp), path, None))
        try:
            handle = os.fdopen(fd, "w", encoding="utf-8", newline="")
        except BaseException:
            os.close(fd)
            raise
        with handle:
            os.fchmod(handle.fileno(), 0o666 & ~_umask())
            for i, piece in enumerate(pieces):
                handle.write(piece)
                if progress is not None and size is not None:
                    progress(count[i] if count is not None else min(i + 1, size), size)
            handle.flush()
            os.fsync(handle.fileno())

    def tree(self, path: Path, fill: Callable[[Path], None]) -> None:
        """Stage the new folder ``path``, which ``fill(folder)`` makes (it must not exist yet)."""
        path = Path(path)
        self.writing = path
        if path.exists():
            raise FileExistsError(f"'{path}' exists")
        holder = Path(tempfile.mkdtemp(prefix=f".{_short(path.name)}.", suffix=".tmp",
                                       dir=_folder(path)))
        self._staged.append((holder / path.name, path, holder))
        fill(holder / path.name)

    def commit(self) -> list[Path]:
        """Rename every staged output over its target, in the order staged; the targets.

        All or nothing here too: each target that exists is first moved aside (renamed beside
        itself); if a rename fails, the targets already renamed are put back as they were, and
        the error is raised with nothing staged left behind.
        """
        done: list[list] = []  # per target renamed or being renamed: [target, where its old self went, placed]
        try:
            for tmp, path, _ in self._staged:
                self.writing = path
                aside = None
                if os.path.lexists(path):
                    aside = Path(tempfile.mkdtemp(prefix=f".{_short(path.name)}.", suffix=".old", dir=_folder(path)))
                entry = [path, aside, False]
                done.append(entry)
                if aside is not None:
                    os.replace(path, aside / "old")
                os.replace(tmp, path)
                entry[2] = True
        except BaseException:
            for path, aside, placed in reversed(done):
                try:
                    if placed:
                        _remove(path)
                    if aside is not None and os.path.lexists(aside / "old"):
                        os.replace(aside / "old", path)
                finally:
                    if aside is not None:
                        shutil.rmtree(aside, ignore_errors=True)
            raise
        for _, aside, _ in done:
            if aside is not None:
                shutil.rmtree(aside, ignore_errors=True)
        for _, _, holder in self._staged:
            if holder is not None:
                shutil.rmtree(holder, ignore_errors=True)
        self._committed, self.writing = True, None
        return [path for _, path, _ in self._staged]

    def discard(self) -> None:
        """Remove everything staged and the folders made; the targets are untouched."""
        for tmp, _, holder in reversed(self._staged):
            _remove(holder if holder is not None else tmp)
        for made in reversed(self._made):  # innermost first, each only if left empty
            try:
                made.rmdir()
            except OSError:
                pass
        self._staged, self._made = [], []
