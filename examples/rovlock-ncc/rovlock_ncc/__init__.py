"""A normalised cross-correlation template tracker with a scale search (a rovlock plugin).

The target is the template cut from the init box (grayscale).  Each update searches a
window of ``search`` times the box around the last position, at ``2 * scales + 1`` template
sizes ``scale_step ** k`` (k = -scales .. scales), with ``cv2.matchTemplate``
(TM_CCOEFF_NORMED: invariant to brightness and contrast changes of the patch), and keeps
the best score, a little penalised per scale step (``scale_penalty``) so that noise does not
make the box breathe.  A best score under ``min_score`` is a lost target (ok=False).  With
``update_rate`` > 0 the template drifts toward what was found (0: the first template only,
which cannot drift off the target but does not follow its look).

Deterministic: no random numbers, so a replay gives the same boxes (rovlock's 100 %
fidelity rule).  The protocol (docs/core.md): ``NCCTracker(**params)``, ``init(frame, box)``,
``update(frame) -> (ok, box)``, and the optional ``name``, ``version``, ``params``,
``fixed_scale``.
"""

from __future__ import annotations

import math
from typing import Any

import cv2
import numpy as np

__version__ = "0.1.0"


class NCCTracker:
    """``NCCTracker(scales=1, scale_step=1.04, search=1.6, min_score=0.35, ...)``."""

    name = "ncc"
    version = __version__
    fixed_scale = False  # it follows scale: the deviation reference is the operator's box

    def __init__(
        self,
        *,
        scales: int = 1,
        scale_step: float = 1.04,
        search: float = 1.6,
        min_score: float = 0.35,
        scale_penalty: float = 0.005,
        update_rate: float = 0.0,
    ) -> None:
        if not (isinstance(scales, int) and 0 <= scales <= 10):
            msg = f"scales={scales!r} must be a whole number from 0 to 10"
            raise ValueError(msg)
        if not (1.0 < float(scale_step) <= 1.5 and 1.0 < float(search) <= 5.0):
            msg = "scale_step must be in (1, 1.5] and search in (1, 5]"
            raise ValueError(msg)
        if not (-1.0 <= float(min_score) < 1.0 and 0.0 <= float(update_rate) <= 1.0):
            msg = "min_score must be in [-1, 1) and update_rate in [0, 1]"
            raise ValueError(msg)
        self._p = {
            "scales": int(scales),
            "scale_step": float(scale_step),
            "search": float(search),
            "min_score": float(min_score),
            "scale_penalty": float(scale_penalty),
            "update_rate": float(update_rate),
        }
        self._templ: np.ndarray | None = None
        self._box = (0.0, 0.0, 0.0, 0.0)
        self.score = math.nan  # the last best score (for the curious)

    @property
    def params(self) -> dict[str, Any]:
        return dict(self._p)

    def init(self, frame_bgr: np.ndarray, box: tuple[float, float, float, float]) -> None:
        gray = cv2.cvtColor(frame_bgr, cv2.COLOR_BGR2GRAY).astype(np.float32)
        x, y, w, h = (float(v) for v in box)
        self._templ = _crop(gray, x, y, w, h)
        self._box = (x, y, w, h)

    def update(self, frame_bgr: np.ndarray) -> tuple[bool, tuple[float, float, float, float]]:
        if self._templ is None:
            msg = "update() before init()"
            raise RuntimeError(msg)
        gray = cv2.cvtColor(frame_bgr, cv2.COLOR_BGR2GRAY).astype(np.float32)
        x, y, w, h = self._box
        p = self._p
        best = (-math.inf, x, y, w, h)
        for k in range(-p["scales"], p["scales"] + 1):
            s = p["scale_step"] ** k
            tw, th = max(4, round(w * s)), max(4, round(h * s))
            templ = cv2.resize(self._templ, (tw, th), interpolation=cv2.INTER_AREA)
            # the search window: `search` times the box about the last centre, in the frame
            cx, cy = x + w / 2, y + h / 2
            sw, sh = tw * p["search"], th * p["search"]
            x0, y0 = max(0, int(cx - sw / 2)), max(0, int(cy - sh / 2))
            x1 = min(gray.shape[1], int(math.ceil(cx + sw / 2)))
            y1 = min(gray.shape[0], int(math.ceil(cy + sh / 2)))
            if x1 - x0 < tw or y1 - y0 < th:
                continue
            res = cv2.matchTemplate(gray[y0:y1, x0:x1], templ, cv2.TM_CCOEFF_NORMED)
            _, score, _, loc = cv2.minMaxLoc(res)
            score -= p["scale_penalty"] * abs(k)
            if score > best[0]:
                best = (score, float(x0 + loc[0]), float(y0 + loc[1]), float(tw), float(th))
        self.score = best[0]
        if not best[0] >= p["min_score"]:
            return False, self._box
        self._box = best[1:]
        if p["update_rate"] > 0:
            seen = cv2.resize(
                _crop(gray, *self._box), self._templ.shape[::-1], interpolation=cv2.INTER_AREA
            )
            self._templ = (1 - p["update_rate"]) * self._templ + p["update_rate"] * seen
        return True, self._box


def _crop(gray: np.ndarray, x: float, y: float, w: float, h: float) -> np.ndarray:
    """The box's pixels, sub-pixel placed (getRectSubPix samples bilinearly)."""
    size = (max(4, round(w)), max(4, round(h)))
    return cv2.getRectSubPix(gray, size, (x + w / 2, y + h / 2))
