"""URDF files shipped with mobman (importable so that they install inside the wheel)."""
