"""The try log and results of a run directory, plain or packed; packing a finished run.

A run (``towelsim reproduce``, ``towelsim compare``) appends one JSON line per try to
``tries.jsonl`` and writes one ``experiments/KEY/result.json`` per finished experiment
(``towelsim.runs.experiment``). That JSON compresses about eight times, and the per-grasp
pictures in ``gallery/`` are needed only to draw ``gallery.png``; a finished run committed
to git needs neither in full. So:

* every reader of the log goes through :func:`read_tries` (or :func:`log_text`), and every
  reader of a result through :func:`towelsim.runs.checkpoint.read_result`: each reads the plain
  file or its gzip form (``tries.jsonl.gz``, ``result.json.gz``);
* :func:`pack_run` (``towelsim pack DIR``) packs a *finished* run: gzips the log and the
  results, drops ``gallery/`` once ``gallery.png`` is drawn from it, and re-encodes
  ``gallery.png`` with a 256-colour palette where that is faithful (:func:`lighten_png`).
  With ``unfinished=True`` (``--unfinished``) it packs a run stopped before it finished, to
  commit its progress: the log and the finished results are gzipped, the checkpoints stay,
  and the pictures stay too (the sheet is drawn again from them as the run goes on), put
  on a palette;
* :func:`unpack_run` turns the packed files back into plain ones. A resumed run
  (``towelsim.runs.campaign``) calls it before anything else, and a merge
  (``towelsim.runs.merge``) unpacks the log it appends to, so the code that appends sees the
  plain files it always saw: no try is lost, none is read twice.

Why a command of its own, not a step of ``--report`` or the end of a run: packing rewrites
files that a run in another process may be appending to, while ``--report`` is meant to run
beside a live run; and the plain log is what one reads while a run goes on (``tail -f``,
``jq``). :func:`pack_run` takes the run's lock (refused while a process holds it: a
running campaign holds it throughout) and, unless told otherwise, refuses a run with an
experiment not finished. A packed run still reports (``--report``), merges and resumes;
resuming leaves it plain, and ``towelsim pack`` packs it again.
"""

from __future__ import annotations

import dataclasses
import io
import json
import shutil
from pathlib import Path

from towelsim.errors import ConfigError
from towelsim.runs import checkpoint
from towelsim.runs.checkpoint import RUN_FILE
from towelsim.runs.experiment import LOG

#: the contact sheet that the per-grasp pictures of ``gallery/`` are drawn into
SHEET = "gallery.png"
#: the per-grasp pictures (``towelsim.planners.viz.grasp_pictures``)
PICTURES = "gallery"
#: a palette re-encoding of a picture is kept only if no channel moves more than this
MAX_PALETTE_ERROR = 16


def log_text(run_dir: Path) -> str:
    """The run's try log as text (``tries.jsonl`` or ``tries.jsonl.gz``; empty if none)."""
    return checkpoint.read_text(Path(run_dir) / LOG) or ""


def read_tries(run_dir: Path) -> list[dict]:
    """The run's tries, one dict per line of the log, plain or packed. Blank lines and a
    torn last line (a crash while it was written) are skipped."""
    rows = []
    for line in log_text(run_dir).splitlines():
        try:
            row = json.loads(line)
        except ValueError:
            continue
        if isinstance(row, dict):
            rows.append(row)
    return rows


def unpack_log(run_dir: Path) -> bool:
    """Make the run's log plain again before it is appended to; True if it was packed."""
    return checkpoint.unpack_file(Path(run_dir) / LOG)


def unpack_run(run_dir: Path) -> list[Path]:
    """Make the log and every result of a run plain again (a run about to resume);
    returns the plain files restored."""
    run_dir = Path(run_dir)
    restored = [run_dir / LOG] if unpack_log(run_dir) else []
    for source in sorted((run_dir / "experiments").glob(f"*/{checkpoint.RESULT}.gz")):
        plain = source.with_name(checkpoint.RESULT)
        if checkpoint.unpack_file(plain):
            restored.append(plain)
    return restored


@dataclasses.dataclass
class PackReport:
    """What :func:`pack_run` did: files packed, bytes before and after, pictures dropped."""

    run_dir: Path
    packed: list[str] = dataclasses.field(default_factory=list)
    pictures_dropped: int = 0
    pictures_lightened: int = 0
    sheet_lightened: bool = False
    bytes_before: int = 0
    bytes_after: int = 0

    def text(self) -> str:
        parts = [f"{len(self.packed)} files gzipped"]
        if self.pictures_dropped:
            parts.append(f"{self.pictures_dropped} gallery pictures dropped")
        if self.pictures_lightened:
            parts.append(f"{self.pictures_lightened} gallery pictures put on a palette")
        if self.sheet_lightened:
            parts.append(f"{SHEET} re-encoded with a palette")
        mb = f"{self.bytes_before / 1e6:.2f} MB -> {self.bytes_after / 1e6:.2f} MB"
        return f"{self.run_dir}: {', '.join(parts)}; {mb}"


def pack_run(run_dir: Path, keep_gallery: bool = False, unfinished: bool = False) -> PackReport:
    """Pack a finished run for committing (see the module's docstring); packing a packed
    run again changes nothing. Refused (:class:`~towelsim.errors.ConfigError`) for a
    directory without a run, a run a process holds, or, without ``unfinished``, a run
    not finished (with it, the pictures are kept whatever ``keep_gallery`` says)."""
    run_dir = Path(run_dir)
    try:
        with checkpoint.exclusive(run_dir, wait=False):
            return _pack_locked(run_dir, keep_gallery, unfinished)
    except BlockingIOError:
        raise ConfigError(
            f"{run_dir} is in use by a running towelsim process: pack it after it finished"
        ) from None


def _pack_locked(run_dir: Path, keep_gallery: bool, unfinished: bool) -> PackReport:
    missing = not_finished(run_dir)
    if missing and not unfinished:
        shown = ", ".join(missing[:6]) + (", ..." if len(missing) > 6 else "")
        raise ConfigError(
            f"{run_dir}: {len(missing)} experiments are not finished ({shown}); pack a run "
            "once it is finished (the command that made it resumes it), or pack its "
            "progress with --unfinished while no process runs it"
        )
    report = PackReport(run_dir, bytes_before=_size(run_dir))
    plain = [run_dir / LOG, *sorted((run_dir / "experiments").glob(f"*/{checkpoint.RESULT}"))]
    for path in plain:
        if path.exists():
            checkpoint.pack_file(path)
            report.packed.append(str(path.relative_to(run_dir)))
    if not (keep_gallery or missing):
        report.pictures_dropped = drop_pictures(run_dir)
    report.pictures_lightened = sum(map(lighten_png, sorted((run_dir / PICTURES).glob("*.png"))))
    report.sheet_lightened = lighten_png(run_dir / SHEET)
    report.bytes_after = _size(run_dir)
    return report


def not_finished(run_dir: Path) -> list[str]:
    """Keys of the experiments of a run (its ``run.json`` identity) with no result."""
    from towelsim.runs.study import experiment_key

    path = Path(run_dir) / RUN_FILE
    if not path.exists():
        raise ConfigError(f"{run_dir} holds no run ({RUN_FILE} is missing)")
    specs = checkpoint.read_json(path).get("identity", {}).get("experiments", [])
    keys = [experiment_key(s["arm"], s["experiment"]) for s in specs]
    return [k for k in keys if not checkpoint.has_result(Path(run_dir) / "experiments" / k)]


def drop_pictures(run_dir: Path) -> int:
    """Remove the per-grasp pictures once the contact sheet drawn from them exists (a
    ``--report`` of the run then keeps that sheet, ``towelsim.reporting.figures.gallery``);
    returns how many went. Without a sheet they stay: they are what it is drawn from."""
    run_dir = Path(run_dir)
    folder = run_dir / PICTURES
    if not (run_dir / SHEET).exists() or not folder.is_dir():
        return 0
    count = sum(1 for p in folder.iterdir() if p.is_file())
    shutil.rmtree(folder)
    return count


def lighten_png(path: Path, max_error: int = MAX_PALETTE_ERROR) -> bool:
    """Re-encode an opaque PNG with a 256-colour palette (Pillow's max-coverage
    quantiser) if no channel of any pixel moves more than ``max_error`` levels and the
    file gets smaller; True if it was rewritten. A palette PNG (already lightened) and a
    PNG with transparency are left as they are."""
    import numpy as np
    from PIL import Image

    path = Path(path)
    if not path.exists():
        return False
    with Image.open(path) as image:
        if image.mode not in ("RGB", "RGBA") or (
            image.mode == "RGBA" and image.getextrema()[3][0] < 255
        ):
            return False
        rgb = image.convert("RGB")
    palette = rgb.quantize(256, method=Image.Quantize.MAXCOVERAGE)
    error = np.abs(np.asarray(rgb, int) - np.asarray(palette.convert("RGB"), int)).max()
    buffer = io.BytesIO()
    palette.save(buffer, "PNG", optimize=True)
    if error > max_error or buffer.tell() >= path.stat().st_size:
        return False
    checkpoint.write_atomic(path, buffer.getvalue())
    return True


def _size(run_dir: Path) -> int:
    return sum(p.stat().st_size for p in Path(run_dir).rglob("*") if p.is_file())
