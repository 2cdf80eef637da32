"""Crash-safe files of a run: atomic writes, per-experiment checkpoints, the try log.

* :func:`write_atomic` writes a temporary file beside the target, flushes and ``fsync``\\ s
  it, then ``os.replace``\\ s it over the target: a reader sees the old or the new file,
  never half of one.
* A checkpoint of an experiment is a JSON file (the commit point) that names the scene
  state file (``scene.save``, one per try index, written *before* the JSON) and holds the
  camera generator's state, the next try index and the records so far. A crash while the
  state file is written leaves the previous checkpoint intact.
* The try log (``tries.jsonl``) is appended and flushed per try *before* the checkpoint is
  committed; :func:`repair_log` drops what a crash left behind (a torn last line, a try
  logged but not checkpointed, which the resumed run makes again, identically).
* A finished run can be *packed* for committing (``towelsim.runs.runfiles``): its try log and
  results become ``NAME.gz`` (:func:`pack_file`); :func:`read_text` and :func:`read_result`
  read either form, and :func:`unpack_file` brings a file back before it is appended to.
"""

from __future__ import annotations

import contextlib
import fcntl
import gzip
import json
import os
import zlib
from pathlib import Path

from towelsim.errors import ConfigError

#: a run directory's identity and metadata (``towelsim.runs.campaign``)
RUN_FILE = "run.json"
CHECKPOINT = "checkpoint.json"
RESULT = "result.json"
#: what a packed file's name adds to the plain name (gzip)
PACKED = ".gz"


@contextlib.contextmanager
def exclusive(directory: Path, wait: bool = True):
    """Hold an exclusive ``flock`` on ``directory/.lock`` while in the block; without
    ``wait``, ``BlockingIOError`` if another process holds it."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    with (directory / ".lock").open("a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def write_atomic(path: Path, text: str | bytes) -> None:
    """Replace ``path`` by ``text`` (or bytes) atomically (temp file, fsync, ``os.replace``)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    with tmp.open("wb" if isinstance(text, bytes) else "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def write_json(path: Path, data) -> None:
    write_atomic(path, json.dumps(data, indent=1) + "\n")


def read_json(path: Path):
    return json.loads(Path(path).read_text())


def state_path(exp_dir: Path, next_try: int) -> Path:
    return Path(exp_dir) / f"state_{next_try:04d}.npz"


def save_checkpoint(exp_dir: Path, scene, data: dict) -> None:
    """Scene state, then the JSON naming it (the commit), then stale state files go."""
    exp_dir = Path(exp_dir)
    exp_dir.mkdir(parents=True, exist_ok=True)
    state = state_path(exp_dir, data["next_try"])
    scene.save(state)
    write_json(exp_dir / CHECKPOINT, {**data, "state": state.name})
    for old in exp_dir.glob("state_*.npz"):
        if old != state:
            old.unlink(missing_ok=True)


def load_checkpoint(exp_dir: Path) -> dict | None:
    path = Path(exp_dir) / CHECKPOINT
    return read_json(path) if path.exists() else None


def append_line(path: Path, line: str) -> None:
    """Append one line with a single write, flushed to the OS (safe across processes)."""
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, (line.rstrip("\n") + "\n").encode())
    finally:
        os.close(fd)


def packed(path: Path) -> Path:
    """Where the packed (gzip) form of ``path`` lives: ``tries.jsonl`` -> ``tries.jsonl.gz``."""
    path = Path(path)
    return path.with_name(path.name + PACKED)


def read_text(path: Path) -> str | None:
    """The text of ``path``, or of its packed form if only that exists; ``None`` if neither.

    The plain file wins when both exist: it is only ever written complete (atomically, or
    appended to after :func:`unpack_file`), so both exist only after a crash between
    writing one form and removing the other, and then they hold the same text."""
    path = Path(path)
    if path.exists():
        return path.read_text()
    if not packed(path).exists():
        return None
    return _gunzip(packed(path)).decode()


def pack_file(path: Path) -> Path:
    """Replace ``path`` by its packed form (gzip; the same bytes for the same text: no
    name, no time in the header); the packed file is written atomically and checked before
    the plain one goes. Returns the packed path."""
    path = Path(path)
    data = path.read_bytes()
    blob = gzip.compress(data, compresslevel=9, mtime=0)
    write_atomic(packed(path), blob)
    if _gunzip(packed(path)) != data:
        raise ConfigError(f"packing {path} gave a file that does not read back; kept it plain")
    path.unlink()
    return packed(path)


def unpack_file(path: Path) -> bool:
    """Bring ``path`` back from its packed form (atomically, then the packed file goes), so
    that it can be appended to; True if there was a packed form. Where both exist, the
    plain one is kept (see :func:`read_text`)."""
    path, source = Path(path), packed(path)
    if not source.exists():
        return False
    if not path.exists():
        write_atomic(path, _gunzip(source))
    source.unlink()
    return True


def _gunzip(path: Path) -> bytes:
    try:
        return gzip.decompress(path.read_bytes())
    except (OSError, EOFError, zlib.error) as err:
        raise ConfigError(
            f"{path} is not a readable gzip file ({err}); restore it (git checkout -- {path}) "
            "or remove it"
        ) from None


def has_result(exp_dir: Path) -> bool:
    """Whether an experiment has finished: its ``result.json``, plain or packed, exists."""
    path = Path(exp_dir) / RESULT
    return path.exists() or packed(path).exists()


def read_result(exp_dir: Path) -> dict | None:
    """A finished experiment's ``result.json`` (plain or packed); ``None`` if unfinished."""
    text = read_text(Path(exp_dir) / RESULT)
    return None if text is None else json.loads(text)


def committed_tries(exp_dir: Path) -> int:
    """How many tries of an experiment are safely recorded."""
    exp_dir = Path(exp_dir)
    result = read_result(exp_dir)
    if result is not None:
        return len(result["records"])
    ckpt = load_checkpoint(exp_dir)
    return ckpt["next_try"] if ckpt else 0


def repair_log(log: Path, experiments_dir: Path) -> int:
    """Keep only the log lines that a checkpoint or result covers; returns lines dropped."""
    log = Path(log)
    if not log.exists():
        return 0
    kept, dropped, seen, limits = [], 0, set(), {}
    for line in log.read_text().splitlines():
        try:
            row = json.loads(line)
            key = (row["experiment_key"], int(row["try_index"]))
        except (ValueError, KeyError, TypeError):
            dropped += 1
            continue
        if key[0] not in limits:
            limits[key[0]] = committed_tries(Path(experiments_dir) / key[0])
        if key in seen or key[1] >= limits[key[0]]:
            dropped += 1
            continue
        seen.add(key)
        kept.append(line)
    if dropped:
        write_atomic(log, "".join(k + "\n" for k in kept))
    return dropped
