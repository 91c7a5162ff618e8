"""Where a run writes its results, so that nothing earlier is lost.

An explicit output directory that already holds results is refused unless the caller forces it,
and then the old results and report are removed first (a stale ``report/`` describing another run
never survives next to new numbers). Without an explicit directory every run gets a new one,
``PARENT/NAME-<UTC time>``, and ``PARENT/latest`` points at it.
"""

from __future__ import annotations

import os
import shutil
from datetime import UTC, datetime
from pathlib import Path

from wfdmpc.config.base import UsageError

# What a run, a compare or a launch leaves in its directory: files and folders it owns.
RESULT_FILES = ("summary.json", "timeseries.nc", "scenario.toml", "verification.jsonl",
                "compare.json", "compare.md")
RESULT_DIRS = ("report", "roles", "logs", "centralized", "distributed")
EVIDENCE = ("summary.json", "timeseries.nc", "compare.json", "verification.jsonl")
RUNS_DIR = Path("runs")  # parent of the new directories, relative to the working directory
LATEST_LINK = "latest"
STAMP_FORMAT = "%Y%m%dT%H%M%SZ"  # no ':' so the name is a valid path everywhere


def results_in(path: Path) -> list[str]:
    """The result files under ``path`` (itself and its ``centralized/``, ``distributed/``)."""
    found = []
    for sub in ("", "centralized", "distributed"):
        d = Path(path) / sub if sub else Path(path)
        found += [str(Path(sub) / f) if sub else f for f in EVIDENCE if (d / f).exists()]
    return found


def clear_results(path: Path) -> None:
    """Remove what a run owns under ``path`` (never other files a person put there)."""
    path = Path(path)
    for name in RESULT_FILES:
        (path / name).unlink(missing_ok=True)
    for name in RESULT_DIRS:
        if (path / name).is_dir():
            shutil.rmtree(path / name)


def _make_dir(path: Path, flag: str) -> None:
    if path.exists() and not path.is_dir():
        raise UsageError(f"{flag} {path}: exists and is not a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / f".wfdmpc-write-probe-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as err:
        raise UsageError(f"{flag} {path}: cannot write there ({err.strerror or err}); "
                         "choose a writable directory") from None


def prepare_explicit(out: Path, *, force: bool, flag: str = "--out") -> Path:
    """``out`` made ready for a new run: refused if it holds results unless ``force``."""
    out = Path(out)
    if out.is_dir():
        found = results_in(out)
        if found and not force:
            raise UsageError(
                f"{flag} {out}: holds the results of an earlier run ({', '.join(found)}); "
                "pass --force to replace them, or choose another directory (without --out "
                "every run gets a new one)")
        if found:
            clear_results(out)
    _make_dir(out, flag)
    return out


def new_run_dir(parent: Path, name: str, now: datetime | None = None) -> Path:
    """A fresh ``parent/name-<UTC time>`` (``-2``, ``-3``… within the same second), with
    ``parent/latest`` pointing at it."""
    parent = Path(parent)
    stamp = (now or datetime.now(UTC)).strftime(STAMP_FORMAT)
    _make_dir(parent, "run directory")
    base = f"{name}-{stamp}"
    out, k = parent / base, 1
    while True:
        try:
            out.mkdir()
            break
        except FileExistsError:
            k += 1
            out = parent / f"{base}-{k}"
    point_latest(parent, out)
    return out


def point_latest(parent: Path, target: Path) -> None:
    """Atomically make ``parent/latest`` a relative symlink to ``target``."""
    link = Path(parent) / LATEST_LINK
    tmp = Path(parent) / f".{LATEST_LINK}.tmp{os.getpid()}"
    tmp.unlink(missing_ok=True)
    tmp.symlink_to(Path(target).name, target_is_directory=True)
    os.replace(tmp, link)


def prepare_run_dir(out: Path | None, *, force: bool, name: str,
                    parent: Path = RUNS_DIR) -> Path:
    """The directory a run writes to: ``out`` checked (see :func:`prepare_explicit`), or a new
    one under ``parent`` when ``out`` is None."""
    if out is not None:
        return prepare_explicit(out, force=force)
    if force:
        raise UsageError("--force needs --out DIR (without --out every run gets a new directory)")
    return new_run_dir(parent, name)
