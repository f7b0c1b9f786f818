"""The ablation models of Self-Mono-SF (Hur & Roth, CVPR 2020, Tables 1-3 and supplementary Tables 8-9).

Each variant is a CPU port of one official class that loads the official ``.ckpt`` layout with a strict
key and shape check (ARCHITECTURE.md section 9):

* :mod:`.camconv`          - the parameter-free CAM-Conv maps (shared by the two CamConv variants);
* :mod:`.monodepth_net`    - ResNet-18 MonoDepth (BatchNorm + ELU), baseline and CamConv;
* :mod:`.monodepth_pipeline` - its test-time pipeline (PIL resize to 256 x 512, [image, mirror] batch);
* the scene-flow variants and their adapters; :mod:`.specs` registers them, :mod:`.configurations`
  names the loss / augmentation ablations (same architecture, another checkpoint).

Importing this package imports nothing heavy.
"""
