id: laundry_detergent
description: a laundry detergent jug with a carrying handle and a cap
parts:
  body:
    shape: box
    size: [0.15, 0.1, 0.2]
    color: body
    material: plastic
    texture: [{pattern: band, v0: 0.25, v1: 0.7, u0: 0.15, u1: 0.85, color: label, print: true, color2: ink}]
  shoulder:
    shape: box
    size: [0.15, 0.09, 0.03]
    position: [0, 0, 0.113]
    color: body
    material: plastic
  handle:
    shape: torus
    radius: 0.035
    tube: 0.011
    arc: 180
    position: [0.035, 0, 0.125]
    rotation: [0, -90, 0]
    color: body
    material: plastic
  cap:
    shape: cylinder
    radius: 0.022
    height: 0.03
    position: [-0.045, 0, 0.14]
    color: cap
    material: plastic
colors: {body: orange, label: white, ink: blue, cap: orange}
instances:
  - {}
  - colors: {body: blue, label: yellow, ink: red, cap: white}
    scale: [1.1, 1.05, 1.15]
  - colors: {body: white, label: teal, ink: white, cap: teal}
    scale: [0.85, 0.9, 0.85]
