id: tea_kettle
description: a kettle with a spout, a top handle and a lid knob
parts:
  body:
    shape: lathe
    profile: [[0, 0], [0.075, 0], [0.085, 0.03], [0.08, 0.09], [0.05, 0.13], [0, 0.13]]
    color: body
    material: metal
  spout:
    shape: cone
    radius: 0.018
    top_radius: 0.007
    height: 0.09
    position: [0.1, 0, 0.085]
    rotation: [0, 50, 0]
    color: body
    material: metal
  handle:
    shape: torus
    radius: 0.055
    tube: 0.008
    arc: 170
    position: [0, 0, 0.12]
    rotation: [0, -90, 0]
    color: handle
    material: plastic
  knob:
    shape: sphere
    radius: 0.012
    position: [0, 0, 0.135]
    color: handle
    material: plastic
colors: {body: silver, handle: black}
instances:
  - {}
  - colors: {body: red, handle: black}
    scale: [0.85, 0.85, 0.95]
    parts: {body: {material: glossy}, spout: {material: glossy}}
