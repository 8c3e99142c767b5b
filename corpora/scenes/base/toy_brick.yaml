id: toy_brick
description: a big toy building brick with studs
parts:
  brick: {shape: box, size: [0.064, 0.032, 0.038], color: body, material: glossy}
  stud_a: {shape: cylinder, radius: 0.0075, height: 0.007, position: [-0.024, -0.008, 0.022], color: body, material: glossy}
  stud_b: {shape: cylinder, radius: 0.0075, height: 0.007, position: [-0.008, -0.008, 0.022], color: body, material: glossy}
  stud_c: {shape: cylinder, radius: 0.0075, height: 0.007, position: [0.008, -0.008, 0.022], color: body, material: glossy}
  stud_d: {shape: cylinder, radius: 0.0075, height: 0.007, position: [0.024, -0.008, 0.022], color: body, material: glossy}
  stud_e: {shape: cylinder, radius: 0.0075, height: 0.007, position: [-0.024, 0.008, 0.022], color: body, material: glossy}
  stud_f: {shape: cylinder, radius: 0.0075, height: 0.007, position: [-0.008, 0.008, 0.022], color: body, material: glossy}
  stud_g: {shape: cylinder, radius: 0.0075, height: 0.007, position: [0.008, 0.008, 0.022], color: body, material: glossy}
  stud_h: {shape: cylinder, radius: 0.0075, height: 0.007, position: [0.024, 0.008, 0.022], color: body, material: glossy}
colors: {body: red}
instances:
  - {}
  - colors: {body: blue}
    scale: 1.5
