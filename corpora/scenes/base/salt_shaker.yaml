id: salt_shaker
description: a salt shaker
parts:
  body:
    shape: lathe
    profile: [[0, 0], [0.02, 0], [0.022, 0.06], [0.016, 0.075], [0, 0.075]]
    color: body
    material: glass
  top: {shape: ellipsoid, radii: [0.016, 0.016, 0.01], position: [0, 0, 0.077], color: silver, material: metal}
colors: {body: white}
instances:
  - {}
  - colors: {body: black}
    scale: [1.2, 1.2, 1.3]
    parts: {body: {material: ceramic}}
