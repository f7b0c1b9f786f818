"""The built-in adapters, as data: the registry imports a factory only when it is used.

Each adapter family lists its specs in its own ``specs.py``; this file only gathers them.
"""

from __future__ import annotations

from monosf.adapters.baselines.specs import SPECS as _BASELINES
from monosf.adapters.registry import AdapterSpec
from monosf.adapters.reported.specs import SPECS as _REPORTED
from monosf.adapters.selfmonosf.specs import SPECS as _SELFMONOSF
from monosf.adapters.selfmonosf_variants.specs import SPECS as _SELFMONOSF_VARIANTS

FOLDER = AdapterSpec(
    name="folder",
    kind="folder",
    task="scene-flow",
    description="Existing predictions in KITTI submission format (disp_0/, disp_1/, flow/), e.g. published outputs.",
    factory="monosf.adapters.folder:FolderAdapter",
    options={"path": "required; the prediction folder"},
)

BUILTIN: list[AdapterSpec] = [FOLDER, *_SELFMONOSF, *_SELFMONOSF_VARIANTS, *_BASELINES, *_REPORTED]
