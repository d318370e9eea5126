"""Small scene files the runner's tests share (text, so each test writes its own copy)."""


def small_sweep_scene(name: str) -> str:
    """A 24×18 glossy sphere under one directional light, swept over flat and Gouraud shading,
    with one reference convergence level: the least a run needs to exercise every stage."""
    return f"""
name = "{name}"
colors = "linear"
[image]
width = 24
height = 18
[[lights]]
kind = "directional"
direction = [-1, -1, -1]
[[materials]]
name = "m"
diffuse = [0.6, 0.5, 0.4]
specular = [0.4, 0.4, 0.4]
shininess = 20
[[objects]]
shape = "sphere"
material = "m"
tessellation = 12
[sweep]
shading = ["flat", "gouraud"]
workflow = ["linear"]
reference_spp = [8]
[reference]
spp = 32
"""
