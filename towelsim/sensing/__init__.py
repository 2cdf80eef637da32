"""Sensing: the simulated Intel RealSense D435 (``sensor``), writing its frames
(``outputs``) and side-camera videos (``video``)."""
