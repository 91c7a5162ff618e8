"""Progress bars for the long silent stretches (the spin-up), shown only when work happens."""

from __future__ import annotations

from typing import Any


class StepsBar:
    """A callable ``(done, total)`` that opens a tqdm bar on its first call (so a spin-up served
    from the cache shows nothing) and closes it at ``done == total``."""

    def __init__(self, desc: str, enabled: bool = True) -> None:
        self.desc, self.enabled = desc, enabled
        self._bar: Any = None

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        if self._bar is None:
            from tqdm import tqdm

            self._bar = tqdm(total=total, desc=self.desc, unit="step", dynamic_ncols=True)
        self._bar.update(done - self._bar.n)
        if done >= total:
            self.close()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
