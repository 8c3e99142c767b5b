id: remote_control
description: a TV remote control with buttons
parts:
  body:
    shape: box
    size: [0.05, 0.18, 0.02]
    color: body
    material: plastic
  power:
    shape: cylinder
    radius: 0.006
    height: 0.006
    position: [0.012, 0.07, 0.011]
    color: red
    material: plastic
  pad:
    shape: cylinder
    radius: 0.014
    height: 0.005
    position: [0, 0.035, 0.011]
    color: button
    material: plastic
  keys:
    shape: box
    size: [0.036, 0.07, 0.004]
    position: [0, -0.035, 0.011]
    color: button
    material: plastic
    texture: [{pattern: checker, count_u: 3, count_v: 5, color: body}]
colors: {body: black, button: grey}
instances:
  - {}
  - colors: {body: navy, button: silver}
    scale: [1.1, 0.9, 1.1]
