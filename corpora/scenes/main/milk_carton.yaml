id: milk_carton
description: a gable-top milk carton
parts:
  body:
    shape: box
    size: [0.07, 0.07, 0.19]
    color: body
    material: paper
    texture: [{pattern: band, v0: 0.2, v1: 0.55, color: label, print: true, color2: ink}]
  gable:
    shape: box
    size: [0.07, 0.05, 0.05]
    position: [0, 0, 0.095]
    rotation: [45, 0, 0]
    color: body
    material: paper
  cap:
    shape: cylinder
    radius: 0.012
    height: 0.015
    position: [0.0, -0.012, 0.122]
    rotation: [-45, 0, 0]
    color: cap
    material: plastic
colors: {body: white, label: blue, ink: white, cap: blue}
instances:
  - {}
  - colors: {body: white, label: red, ink: white, cap: red}
    scale: [1.3, 1.3, 1.2]
