"""Writing a build's FMUs into the user's folder: all of them or none, under names no other build uses.

Both builders (``builder.py`` and ``native/build.py``) write each FMU to a temporary file that
:func:`tempfile.mkstemp` names in the destination folder, then rename every one over the old
FMU only once all are written (:func:`staged_folder`):

- concurrent builds into one folder never share a temporary name, so each finishes (the last
  rename of a name wins; every build writes equivalent FMUs);
- a build that fails on the way, for any reason (a compiler's fault, a broken binary, a full
  disk, Ctrl-C), removes its temporary files and the folders it made: the destination is as it
  was, its old FMUs untouched;
- the rename stays within one file system, so each FMU is replaced atomically.

Errors name the user's path, never a temporary one: the temporary names are gone once the
build has failed and would mean nothing to the user.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import shutil
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _naming(error: OSError, shown: Path, strerror: str | None = None) -> OSError:
    """``error`` again, naming ``shown`` (the user's path) instead of the file it named."""
    return OSError(error.errno, strerror or error.strerror or str(error), str(shown))


def check_targets(folder: Path, names: Iterable[str]) -> None:
    """Refuse, before any work, a destination whose FMU name is taken by something that is not a
    file (a folder, a device): the final rename would fail only after the whole build."""
    for name in names:
        target = folder / name
        if target.exists() and not target.is_file():
            kind = "a folder" if target.is_dir() else "not a regular file"
            raise OSError(errno.EEXIST, f"it exists and is {kind}; the build writes the FMU under this name",
                          str(target))


class StagedFolder:
    """The FMUs one build writes into ``folder``, each under a temporary name until :meth:`commit`."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self._pending: list[tuple[Path, Path]] = []  # (temporary, final), in the order written
        self._made: list[Path] = []  # the folders this build created, outermost first

    def open(self) -> None:
        """Create the destination and any missing parents, remembering which this build made."""
        missing = []
        for parent in (self.folder, *self.folder.parents):
            if parent.exists():
                break
            missing.append(parent)
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise _naming(error, self.folder) from None
        self._made = list(reversed(missing))

    @contextlib.contextmanager
    def file(self, name: str) -> Iterator[Path]:
        """Yield a new temporary path in the folder for the file ``name``; it takes that name at
        :meth:`commit`. An OSError writing it names ``folder / name``."""
        final = self.folder / name
        try:
            handle, temporary = tempfile.mkstemp(dir=self.folder, prefix=f".{name}.", suffix=".part")
        except OSError as error:
            raise _naming(error, final) from None
        os.close(handle)
        self._pending.append((Path(temporary), final))  # listed before anything can fail: abort removes it
        try:
            os.chmod(temporary, 0o666 & ~_umask())  # mkstemp makes it private; an FMU is not
            yield Path(temporary)
        except OSError as error:
            # a write to the temporary file (a full disk has no file name); an error on another
            # file (a source the build reads) keeps its own name
            if error.filename in (None, temporary):
                raise _naming(error, final) from None
            raise

    def commit(self) -> None:
        """Rename every temporary file over its final name."""
        for temporary, final in self._pending:
            try:
                os.replace(temporary, final)
            except OSError as error:
                raise _naming(error, final) from None

    def abort(self) -> None:
        """Remove the temporary files still there and the folders this build made (if empty)."""
        for temporary, _ in self._pending:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(temporary)
        for folder in reversed(self._made):  # deepest first; one another build wrote into stays
            with contextlib.suppress(OSError):
                folder.rmdir()


@contextlib.contextmanager
def staged_folder(folder: str | Path, names: Iterable[str] = ()) -> Iterator[StagedFolder]:
    """A :class:`StagedFolder` for ``folder``: committed if the block succeeds, else aborted.

    ``names`` (the FMUs the build will write) are checked first with :func:`check_targets`.
    """
    stage = StagedFolder(Path(folder))
    check_targets(stage.folder, names)
    stage.open()
    try:
        yield stage
        stage.commit()
    except BaseException:  # KeyboardInterrupt too: Ctrl-C leaves the folder as it was
        stage.abort()
        raise


def _error_parts(error: OSError) -> tuple[int | None, str, list[str]]:
    """An OSError's errno, text and the paths it names. A ``shutil.Error`` (``copytree``'s list
    of the files it could not copy) gives its first file's."""
    if isinstance(error, shutil.Error) and error.args and isinstance(error.args[0], list) and error.args[0]:
        source, target, why = error.args[0][0]
        parsed = re.match(r"\[Errno (\d+)\] ([^:]*)", str(why))
        return (int(parsed[1]) if parsed else None, parsed[2] if parsed else str(why),
                [str(source), str(target)])
    return error.errno, error.strerror or str(error), [os.fsdecode(name) for name in (error.filename, error.filename2)
                                                        if name is not None]


@contextlib.contextmanager
def scratch_folder(prefix: str, shown: Path) -> Iterator[Path]:
    """A temporary folder for a build's intermediate files, removed afterwards.

    An OSError on a temporary file (one under the system's temporary folder, outside ``shown``:
    this folder's, or pythonfmu's own), or on no file at all, names ``shown``, the user's
    destination, and says that the system's temporary folder is where it happened: a full
    ``/tmp`` is then something the user can act on (``TMPDIR``), and no temporary name reaches
    the message.
    """
    root = Path(tempfile.gettempdir()).resolve()
    destination = shown.resolve()
    try:
        with tempfile.TemporaryDirectory(prefix=prefix) as scratch:
            yield Path(scratch)
    except OSError as error:
        number, text, names = _error_parts(error)
        temporary = [name for name in names if Path(name).resolve().is_relative_to(root)
                     and not Path(name).resolve().is_relative_to(destination)]
        # no name at all: a write to a zip archive (pythonfmu's raw FMU, say) names no file; the
        # writes into the destination were named by StagedFolder.file already
        if names and not temporary:
            raise
        raise OSError(number, f"{text} (in the build's temporary files under {root}; TMPDIR moves them)",
                      str(shown)) from None
