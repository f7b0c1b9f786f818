"""The built-in adapters, as data: the registry imports a factory only when it is used."""

from __future__ import annotations

from adapters.baselines.specs import SPECS as _BASELINES
from adapters.registry import AdapterSpec
from adapters.selfmonosf.specs import SPECS as _SELFMONOSF

BUILTIN: list[AdapterSpec] = [
    AdapterSpec(
        name="folder",
        kind="folder",
        task="scene-flow",
        description="Existing predictions in KITTI submission format (disp_0/, disp_1/, flow/), e.g. published outputs.",
        factory="adapters.folder:FolderAdapter",
        options={"path": "required; the prediction folder"},
    ),
]

from adapters.reported.specs import SPECS as _REPORTED  # noqa: E402

BUILTIN += _REPORTED
BUILTIN += _BASELINES
BUILTIN += _SELFMONOSF
