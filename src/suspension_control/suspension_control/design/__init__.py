"""Offline controller design: models, weights, LMI H-infinity synthesis, criterion, Skyhook,
discretization and the vertex-controller file (docs/design.md). Plain Python, no ROS."""
