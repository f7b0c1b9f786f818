"""Baselines that run without weights: OpenCV stereo and optical flow, and trivial floors."""
