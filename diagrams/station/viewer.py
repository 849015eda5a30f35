"""Drake's own Meshcat, served on loopback only (docs/drake_notes.md)."""

import logging

from pydrake.geometry import Meshcat, MeshcatParams


def StartMeshcat(*, announce=False):
    """A Meshcat server bound to localhost (no LCM), looking at the x-z plane
    of the arms from -y, so x points right and z up as in the papers.

    Args:
        announce: let Drake log the server's URL (a live view); a server made
            only to record a replay stays quiet.
    """
    # pydrake's "drake" logger drives Drake's own (spdlog) level.
    logger = logging.getLogger("drake")
    previous = logger.level
    if not announce:
        logger.setLevel(logging.WARNING)
    try:
        meshcat = Meshcat(MeshcatParams(host="localhost"))
    finally:
        logger.setLevel(previous)
    meshcat.SetCameraPose([0.0, -0.45, 0.12], [0.0, 0.0, 0.1])
    return meshcat
