"""Output files that are whole or absent.

Every file the command line, the figures and the experiments write goes through
`atomic_path`: the content is written to a temporary file in the target folder, which is
renamed onto the target only once complete (`os.replace` is atomic on one file system). An
interrupted run leaves the old file, or none, never a truncated one; a process killed
outright (SIGKILL) can leave a hidden `.name.XXXX.suffix` temporary beside the target.

`prepare_output` is called for every output path before any computing starts, so a run
that cannot write its result fails in a second, not after minutes of simulation.
"""

import contextlib
import os
import pathlib
import tempfile


def prepare_output(path, *, suffixes: tuple[str, ...] | None = None,
                   what: str = "output") -> pathlib.Path:
    """Check that `path` can be written: the name is not empty, its suffix is one of
    `suffixes`, it is not a folder, no folder above it is a file, and its folder accepts a
    new file (folders missing are created for the check and removed again; the write
    creates them). Returns the path."""
    if str(path).strip() in ("", "."):  # argparse turns "" into Path(".")
        raise ValueError(f"{what} is empty: give a file name")
    path = pathlib.Path(path)
    if suffixes is not None and path.suffix.lower() not in suffixes:
        raise ValueError(f"{what} {path} must end in {' or '.join(suffixes)}")
    if path.is_dir():
        raise ValueError(f"{what} {path} is a folder, not a file name")
    for parent in path.parents:
        if parent.exists() and not parent.is_dir():
            raise ValueError(f"{what} {path}: {parent} is a file, not a folder")
    created = []  # only folders this call made, made one level at a time
    try:
        for folder in reversed(path.parents):
            try:
                os.mkdir(folder)
                created.append(folder)
            except FileExistsError:
                pass
        with tempfile.NamedTemporaryFile(dir=path.parent, prefix=f".{path.name}.",
                                         suffix=".probe"):
            pass
    except OSError as err:
        reason = err.strerror or str(err)
        raise ValueError(f"{what} {path}: cannot write there ({reason})") from None
    finally:
        for folder in reversed(created):  # deepest first: leave no empty folder behind
            with contextlib.suppress(OSError):
                folder.rmdir()
    return path


def _read_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_UMASK = _read_umask()  # read once: os.umask can only be read by setting it


def _umask() -> int:
    return _UMASK


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside `path` (same suffix, so writers that read the format
    off the name still work); on success it replaces `path`, on error it is removed."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix)
    os.close(fd)
    try:
        yield pathlib.Path(tmp)
        with open(tmp, "rb+") as fh:  # on disk before the rename makes it visible
            os.fsync(fh.fileno())
        # mkstemp makes the file private (0600); give it the mode a plain open() would,
        # or that of the file it replaces.
        mode = path.stat().st_mode & 0o777 if path.exists() else 0o666 & ~_umask()
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_text(path, text: str) -> None:
    """Write `text` to `path` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def save_figure(fig, path, **kwargs) -> None:
    """`fig.savefig(path, **kwargs)` atomically (the format from the suffix of `path`)."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, **kwargs)
