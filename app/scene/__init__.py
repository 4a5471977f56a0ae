"""The interactive 3D scene (viser): the only package that imports viser."""
