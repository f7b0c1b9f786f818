"""An example monosf-bench plugin: a "median-shift" flow model that predicts one constant motion.

The entry point names :func:`specs`; the registry calls it and imports :class:`ConstantFlow` only when
the adapter is created.
"""

from __future__ import annotations

import numpy as np
from monosf.adapters.base import Adapter, FramePair, Prediction
from monosf.adapters.registry import AdapterSpec


def specs() -> list[AdapterSpec]:
    return [
        AdapterSpec(
            name="example-constant-flow",
            kind="model",
            task="flow",
            description="Example plugin: the same optical flow (u, v) at every pixel.",
            factory="monosf_example_plugin:ConstantFlow",
            options={"u": "0.0; horizontal flow in px", "v": "0.0; vertical flow in px"},
        )
    ]


class ConstantFlow(Adapter):
    name = "example-constant-flow"
    task = "flow"

    def __init__(self, u: float = 0.0, v: float = 0.0) -> None:
        self.u, self.v = float(u), float(v)

    def predict(self, pair: FramePair) -> Prediction:
        height, width = pair.size
        flow = np.empty((height, width, 2), dtype=np.float32)
        flow[..., 0], flow[..., 1] = self.u, self.v
        return Prediction(flow=flow)

    def describe(self) -> dict:
        return {"adapter": self.name, "task": self.task, "u": self.u, "v": self.v}
