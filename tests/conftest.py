"""Shared fixtures. Every test leaves no process and no global state behind."""

from __future__ import annotations

import os

os.environ.setdefault("MPLBACKEND", "Agg")
