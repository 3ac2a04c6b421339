"""Exactly-once episode commits for a LeRobot dataset: a write-ahead journal around LeRobot's writer.

An episode is saved in three steps: LeRobot's writer adds its files (a data file, an episodes
metadata file) and rewrites ``meta/info.json``, ``meta/stats.json`` and ``meta/tasks.parquet`` in
place; then dexgym appends the episode to ``meta/dexgym.json`` (written atomically). A process
killed between or inside these steps must neither lose a finished episode nor keep it twice (a
resume counts the episodes of ``dexgym.json``: an episode LeRobot kept but ``dexgym.json`` did not
would be collected again).

The protocol (a write-ahead journal, as in a database):

1. **begin**: the metadata files LeRobot rewrites are copied, and the list of the dataset's files is
   noted, into ``.dexgym-txn/`` -- built as ``.dexgym-txn.tmp/`` and renamed, so the journal exists
   whole or not at all;
2. LeRobot writes the episode;
3. **written**: ``.dexgym-txn/written.json`` records the episode's ``dexgym.json`` entry;
4. ``meta/dexgym.json`` is replaced with the entry appended;
5. **end**: the journal is renamed away and deleted.

:func:`recover`, run before a dataset is resumed, finishes or undoes an interrupted commit: with
``written.json`` the LeRobot write is complete, so the entry is added to ``dexgym.json`` if it is
not there yet (roll forward); without it, every file the write added is deleted and the rewritten
metadata files are restored (roll back: the episode is collected again, from the same seed). The
first episode creates the dataset in a staging folder ``.<name>.dexgym-new`` beside it, renamed into
place once it holds the episode and ``dexgym.json``; a staging folder left by a kill is deleted.

A collection holds an exclusive ``flock`` on the dataset folder, so a second collector on the same
folder (whose recovery would undo the first's open commit) is refused.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

META_FILE = "dexgym.json"
TXN, TXN_TMP, TXN_OLD = ".dexgym-txn", ".dexgym-txn.tmp", ".dexgym-txn.old"
#: The files LeRobot's writer rewrites in place when it adds an episode.
REWRITTEN = ("meta/info.json", "meta/stats.json", "meta/tasks.parquet")


def _json_default(x: Any) -> Any:
    import numpy as np

    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    return str(x)


def write_json_atomic(path: Path, payload: dict) -> None:
    """Write ``payload`` to ``path`` so that a reader sees the old file or the new one, never a part."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".dexgym", suffix=".json")
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(payload, f, indent=2, default=_json_default)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def staging_dir(root: Path) -> Path:
    """Where the first episode of a new dataset at ``root`` is written before it is renamed into place."""
    return root.parent / f".{root.name}.dexgym-new"


def _files(root: Path) -> list[str]:
    skip = {TXN, TXN_TMP, TXN_OLD}
    out = []
    for p in root.rglob("*"):
        rel = p.relative_to(root)
        if rel.parts[0] in skip or not p.is_file():
            continue
        out.append(str(rel))
    return sorted(out)


def _remove(path: Path) -> None:
    if path.is_dir():
        shutil.rmtree(path)
    elif path.exists():
        path.unlink()


def has_open_commit(root: Path) -> bool:
    """True if ``root`` holds the journal of an interrupted (or running) episode commit."""
    return (Path(root) / TXN).exists()


def recover(root: str | Path, log: Callable[[str], None] | None = None) -> str:
    """Finish or undo an interrupted episode commit at ``root`` (see the module docstring).

    Returns what was done: ``"clean"`` (nothing to do), ``"rolled forward"`` or ``"rolled back"``.
    Call it only while no collection writes ``root`` (:class:`DatasetLock`).
    """
    root = Path(root)
    staging = staging_dir(root)
    if staging.exists():  # a first episode that never got renamed into place: nothing of it was committed
        shutil.rmtree(staging)
    for stale in (root / TXN_TMP, root / TXN_OLD):
        _remove(stale)
    txn = root / TXN
    if not txn.exists():
        return "clean"
    record = json.loads((txn / "journal.json").read_text())
    written = txn / "written.json"
    meta_path = root / "meta" / META_FILE
    if written.exists():
        entry = json.loads(written.read_text())["entry"]
        meta = json.loads(meta_path.read_text())
        if len(meta["episodes"]) == entry["index"]:
            meta["episodes"].append(entry)
            write_json_atomic(meta_path, meta)
        outcome = "rolled forward"
    else:
        before = set(record["files"])
        for rel in _files(root):
            if rel not in before:
                (root / rel).unlink()
        for rel in REWRITTEN:
            saved = txn / "backup" / rel
            if saved.exists():
                shutil.copy2(saved, root / rel)
        for d in sorted((p for p in root.rglob("*") if p.is_dir()), key=lambda p: len(p.parts), reverse=True):
            if d.name != TXN and TXN not in d.parts and not any(d.iterdir()):
                d.rmdir()  # empty folders the write created (a new chunk)
        outcome = "rolled back"
    os.rename(txn, root / TXN_OLD)
    shutil.rmtree(root / TXN_OLD)
    if log is not None:
        log(f"{root}: an interrupted episode commit (episode {record['episode']}) was {outcome}")
    return outcome


@contextlib.contextmanager
def commit(root: Path, episode: int, entry: dict[str, Any], meta: dict[str, Any]) -> Iterator[None]:
    """Journal the LeRobot write of ``episode`` done in the ``with`` body, then record ``entry`` in ``meta``.

    On normal exit ``meta["episodes"]`` has ``entry`` appended and ``meta/dexgym.json`` is written.
    An exception in the body rolls the write back at once (the process lives; only a kill leaves the
    journal for :func:`recover`).
    """
    tmp = root / TXN_TMP
    _remove(tmp)
    (tmp / "backup" / "meta").mkdir(parents=True)
    for rel in REWRITTEN:
        if (root / rel).exists():
            shutil.copy2(root / rel, tmp / "backup" / rel)
    (tmp / "journal.json").write_text(json.dumps({"episode": episode, "files": _files(root)}))
    os.rename(tmp, root / TXN)  # the journal now exists, whole
    try:
        yield
    except BaseException:
        recover(root)
        raise
    write_json_atomic(root / TXN / "written.json", {"entry": entry})
    meta["episodes"].append(entry)
    write_json_atomic(root / "meta" / META_FILE, meta)
    os.rename(root / TXN, root / TXN_OLD)
    shutil.rmtree(root / TXN_OLD)


class DatasetLock:
    """An exclusive, non-blocking ``flock`` on a folder: one collection per dataset at a time.

    The lock is on the folder's inode, so it follows the staging folder when it is renamed into place.
    """

    def __init__(self) -> None:
        self._fd: int | None = None

    def acquire(self, folder: Path) -> None:
        fd = os.open(folder, os.O_RDONLY)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise ValueError(
                f"--out {folder} is being written by another collection; refusing to write it too"
            ) from None
        self.release()
        self._fd = fd

    def release(self) -> None:
        if self._fd is not None:
            with contextlib.suppress(OSError):
                fcntl.flock(self._fd, fcntl.LOCK_UN)
                os.close(self._fd)
            self._fd = None

    def __del__(self) -> None:
        self.release()
