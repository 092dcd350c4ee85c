"""json_ready: NaN/inf become null, numpy values Python ones, so json.dumps writes strict JSON."""

from __future__ import annotations

import json
import math

import numpy as np

from drumgen.core.json_ready import json_ready


def test_values_become_strict_json() -> None:
    data = {1: np.float64(math.nan), "a": (np.int64(3), np.array([1.5, math.inf])),
            "b": [{"c": -math.inf, "d": np.bool_(True)}], "e": "text"}
    got = json_ready(data)
    assert got == {"1": None, "a": [3, [1.5, None]], "b": [{"c": None, "d": True}], "e": "text"}
    assert type(got["a"][0]) is int
    json.dumps(got, allow_nan=False)  # raises on any NaN or inf left
