"""Output files, checked before the work starts and written so that nothing already there is lost.

`check_output` refuses an output that is an input (or the same file under another
name), a directory, a FIFO or device, or in a folder we cannot write; so a run never
ends with a traceback after the work, nor overwrites what it read. `atomic_write`
writes to a temporary file beside the target and renames it over the target only when
complete: a full disk or a crash leaves the old file whole and no stray temporary.
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
from pathlib import Path
from collections.abc import Iterable, Iterator

from botlab.errors import BotlabError


def same_file(a: str | os.PathLike, b: str | os.PathLike) -> bool:
    """True when both name the same file (also through links), or the same path when neither exists."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return Path(a).resolve() == Path(b).resolve()


def check_output(path: str | os.PathLike, inputs: Iterable[str | os.PathLike | None] = (), what: str = "output",
                 create_parent: bool = False) -> Path:
    """`path` if it may be written; BotlabError naming the problem otherwise."""
    out = Path(path)
    for src in inputs:
        if src and same_file(out, src):
            raise BotlabError(f"{what} {out} is the input {src}: choose another name (an input is never overwritten)")
    if out.is_dir():
        raise BotlabError(f"{what} {out} is a directory: give a file name inside it")
    if out.exists() or out.is_symlink():
        try:
            mode = os.stat(out).st_mode
        except OSError as exc:
            raise BotlabError(f"{what} {out}: {exc.strerror}") from None
        if not stat.S_ISREG(mode):
            raise BotlabError(f"{what} {out} is not a regular file (a device or FIFO): choose a file")
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.exists() and create_parent:
        try:
            parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise BotlabError(f"{what} {out}: cannot create folder {parent}: {exc.strerror}") from None
    if not parent.is_dir():
        raise BotlabError(f"{what} {out}: folder {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise BotlabError(f"{what} {out}: folder {parent} is not writable")
    if out.exists() and not os.access(out, os.W_OK):
        raise BotlabError(f"{what} {out} exists and is not writable")
    return out


def write_error(path: str | os.PathLike, exc: OSError) -> BotlabError:
    """The clear error for a failed write (a full disk says so)."""
    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        return BotlabError(f"cannot write {path}: the disk is full ({exc.strerror}); nothing was replaced")
    return BotlabError(f"cannot write {path}: {exc.strerror or exc}")


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "w", **open_kwargs) -> Iterator:
    """Open a temporary file beside `path`; on success it replaces `path`, on any failure it is removed."""
    target = Path(path)
    tmp = target.with_name(f".{target.name}.tmp{os.getpid()}")
    try:
        with open(tmp, mode, **open_kwargs) as fh:
            yield fh
        os.replace(tmp, target)
    except OSError as exc:
        raise write_error(target, exc) from None
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
