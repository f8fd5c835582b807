"""Animated scenes for the animation tests: a moving camera, moving objects, and a
moving camera far from the origin (camera-relative accuracy)."""
from __future__ import annotations

MOVING_CAMERA = """
render { frames 0..47  fps 24  width 48  height 36  samples 1 }
let a = time * 2 * pi / 2
camera { position (7 * sin(a), 2.5 + 0.5 * sin(time), 7 * cos(a))  look_at (0, 0.8, 0)  up (0, 1, 0)  fov 50 }
light { position (10, 12, 8)  emission (9000, 9000, 9000) }
material floor { color (0.8, 0.8, 0.8) }
material red { color (0.9, 0.2, 0.2)  reflection 0.3  shininess 20 }
material blue { color (0.2, 0.3, 0.9)  shininess 10 }
plane { normal (0, 1, 0)  material floor }
for i in 0..6 {
    let b = i * 2 * pi / 6
    sphere { radius 0.5  position (2.5 * cos(b), 0.5, 2.5 * sin(b))  material red }
}
box { extents (0.6, 0.6, 0.6)  position (0, 0.6, 0)  rotation (0, 30, 0)  material blue }
torus { major 0.8  minor 0.15  position (0, 1.6, 0)  rotation (90, 0, 0)  material blue }
"""

MOVING_OBJECTS = """
render { frames 0..47  fps 24  width 48  height 36  samples 1 }
camera { position (0, 3, 9)  look_at (0, 1, 0)  fov 50 }
light { position (6, 10, 8)  emission (7000, 7000, 7000) }
material floor { color (0.7, 0.8, 0.7) }
material ball { color (0.9, 0.6, 0.1)  shininess 30 }
plane { normal (0, 1, 0)  material floor }
let t = mod(time, 1)
let h = 4 * t * (1 - t)
sphere { radius 0.5 + 0.1 * sin(time * 5)  position (-1.5, 0.5 + 2 * h, 0)  material ball }
group { translate (1.5, 1, 0)  rotate (0, time * 90, time * 30)
    box { extents (0.5, 0.3, 0.4)  material ball }
}
subtract { material ball
    box { extents (0.6, 0.6, 0.6)  position (0, 0.6, -2) }
    sphere { radius 0.75  position (0, 0.6 + sin(time * 3) * 0.3, -2) }
}
for i in 0..5 {
    sphere { radius 0.3  position (i - 2, 0.3, 2)  material ball }
}
"""

FAR_CAMERA = """
render { frames 0..47  fps 24  width 48  height 36  samples 1 }
let base = (100000, 0, 100000)
camera { position base + (6 * sin(time), 2, 6 * cos(time))  look_at base + (0, 0.5, 0)  fov 50 }
light { position base + (5, 10, 5)  emission (6000, 6000, 6000) }
material m { color (0.8, 0.7, 0.6) }
plane { normal (0, 1, 0)  material m }
for i in 0..5 {
    box { extents (0.3, 0.5, 0.3)  position base + (i - 2, 0.5, 0)  material m }
}
sphere { radius 0.4  position base + (0, 1.5 + 0.3 * sin(time * 4), 0)  material m }
"""

SCENES = {"moving_camera": MOVING_CAMERA, "moving_objects": MOVING_OBJECTS, "far_camera": FAR_CAMERA}


def write(tmp_path, name: str):
    path = tmp_path / f"{name}.sdf"
    path.write_text(SCENES[name], encoding="utf-8")
    return path
