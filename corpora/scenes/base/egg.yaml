id: egg
description: an egg lying on its side
parts:
  shell: {shape: ellipsoid, radii: [0.029, 0.021, 0.021], color: shell, material: matte}
colors: {shell: off_white}
instances:
  - {}
  - colors: {shell: tan}
    scale: 1.1
