"""Loaded designs shared by the review sessions and the previews of one server.

Loading the pavilion takes seconds, so a design is loaded once per content and kept for the
next reviewer; the key is the stored design's content hash and load options, so a design
deleted and uploaded again with other options is loaded again.
"""

from __future__ import annotations

import json
import logging
import threading
from collections import OrderedDict
from collections.abc import Callable
from typing import Any

from planner import load_design
from planner.design import Design
from planner.formats.params import DesignParams

log = logging.getLogger(__name__)

#: Designs kept in memory (the pavilion takes about 20 MB with its contact graph).
CACHE_SIZE = 6


def load_options(design: dict[str, Any]) -> dict[str, Any]:
    """Keyword arguments of ``planner.load_design`` for a design as the API describes it: its
    file name and its design parameters (:class:`planner.formats.params.DesignParams`)."""
    options = DesignParams.model_validate(design.get("options") or {})
    return {"filename": design.get("filename") or "design.zip", **options.load_options()}


def _key(design: dict[str, Any]) -> str:
    o = load_options(design)
    return f"{design.get('content_hash')}|{json.dumps(o, sort_keys=True, default=list)}"


class DesignCache:
    """Designs by content, loaded at most once at a time per content (thread-safe)."""

    def __init__(self, size: int = CACHE_SIZE) -> None:
        self.size = size
        self._lock = threading.Lock()
        self._loading: dict[str, threading.Lock] = {}
        self._designs: OrderedDict[str, Design] = OrderedDict()

    def get(self, design: dict[str, Any], fetch: Callable[[], bytes]) -> Design:
        """The loaded design described by ``design`` (an API document); ``fetch`` gives its
        file when it is not loaded yet."""
        key = _key(design)
        with self._lock:
            if key in self._designs:
                self._designs.move_to_end(key)
                return self._designs[key]
            gate = self._loading.setdefault(key, threading.Lock())
        with gate:
            with self._lock:
                if key in self._designs:
                    return self._designs[key]
            loaded = load_design(fetch(), **load_options(design))
            # Warm the cached figures here, once, rather than in concurrent sessions.
            _ = loaded.neighbors, loaded.supports, loaded.bbox
            with self._lock:
                self._designs[key] = loaded
                self._loading.pop(key, None)
                while len(self._designs) > self.size:
                    self._designs.popitem(last=False)
            log.info("loaded design %s (%d elements)", design.get("id"), len(loaded.elements))
            return loaded
