"""Drake's own Meshcat, served on loopback only (SPEC §6)."""

from pydrake.geometry import Meshcat, MeshcatParams


def StartMeshcat():
    """A Meshcat server bound to localhost; no LCM is involved."""
    return Meshcat(MeshcatParams(host="localhost"))
