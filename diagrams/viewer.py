"""Drake's own Meshcat, served on loopback only (SPEC §6)."""

from pydrake.geometry import Meshcat, MeshcatParams


def StartMeshcat():
    """A Meshcat server bound to localhost (no LCM), looking at the x-z plane
    of the arms from -y, so x points right and z up as in the papers."""
    meshcat = Meshcat(MeshcatParams(host="localhost"))
    meshcat.SetCameraPose([0.0, -0.45, 0.12], [0.0, 0.0, 0.1])
    return meshcat
