"""Self-Supervised Monocular Scene Flow (Hur & Roth, CVPR 2020) in plain PyTorch.

A CPU port of the official ``MonoSceneFlow`` that loads the official ``.ckpt`` files unchanged. Modules:

* :mod:`.layers`       - network blocks (feature pyramid, decoders, upconvs, context network);
* :mod:`.correlation`  - the 81-channel cost volume;
* :mod:`.warping`      - the scene-flow warping layer;
* :mod:`.geometry`     - intrinsics, depth, back-projection and projection;
* :mod:`.network`      - the coarse-to-fine network and its two-pass test-time forward;
* :mod:`.postprocess`  - un-flipping and the border blend of the two passes;
* :mod:`.pipeline`     - the official test-time pipeline from uint8 images to KITTI outputs;
* :mod:`.checkpoint`   - official / bare checkpoints with a strict key and shape check;
* :mod:`.intrinsics`   - K from the frame's calibration or the official width lookup;
* :mod:`.adapter`, :mod:`.specs` - the ``selfmonosf`` adapter and its registry entry;
* :mod:`.onnx_export`, :mod:`.onnx_backend` - one network pass as ONNX, run by onnxruntime.

Importing this package imports nothing heavy; onnxruntime is imported only by the ONNX backend.
"""
