id: computer_mouse
description: a computer mouse
parts:
  shell: {shape: ellipsoid, radii: [0.03, 0.055, 0.02], color: shell, material: plastic}
  wheel: {shape: cylinder, radius: 0.006, height: 0.004, position: [0, 0.025, 0.017], rotation: [0, 90, 0], color: dark_grey, material: matte}
colors: {shell: white}
instances:
  - {}
  - colors: {shell: black}
    scale: [1.05, 0.9, 1.1]
