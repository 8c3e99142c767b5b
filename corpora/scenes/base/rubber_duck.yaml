id: rubber_duck
description: a rubber duck
parts:
  body: {shape: ellipsoid, radii: [0.045, 0.035, 0.03], color: body, material: plastic}
  head: {shape: sphere, radius: 0.022, position: [0.025, 0, 0.04], color: body, material: plastic}
  beak: {shape: ellipsoid, radii: [0.012, 0.01, 0.005], position: [0.048, 0, 0.038], color: orange, material: plastic}
colors: {body: yellow}
instances:
  - {}
  - colors: {body: pink}
    scale: 1.3
