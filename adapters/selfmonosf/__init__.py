"""Self-Supervised Monocular Scene Flow (Hur & Roth, CVPR 2020) in plain PyTorch.

A CPU port of the official ``MonoSceneFlow`` that loads the official ``.ckpt`` files unchanged. Modules:

* :mod:`.layers`       - network blocks (feature pyramid, decoders, upconvs, context network);
* :mod:`.correlation`  - the 81-channel cost volume;
* :mod:`.warping`      - the scene-flow warping layer;
* :mod:`.geometry`     - intrinsics, depth, back-projection and projection;
* :mod:`.network`      - the coarse-to-fine network and its two-pass test-time forward;
* :mod:`.pipeline`     - the official test-time pipeline from uint8 images to KITTI outputs;
* :mod:`.checkpoint`, :mod:`.intrinsics`, :mod:`.adapter`, :mod:`.onnx_export`, :mod:`.onnx_backend`.

Importing this package imports nothing heavy; onnxruntime is imported only by the ONNX backend.
"""
