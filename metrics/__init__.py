"""Pure-numpy scoring: KITTI 2015 scene-flow outlier metrics and monocular depth errors.

Nothing in this package imports torch; it reads prediction files and ground truth and returns counts.
"""
