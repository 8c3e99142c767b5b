id: scissors
description: a pair of scissors lying open
parts:
  blade_a:
    shape: box
    size: [0.012, 0.1, 0.003]
    position: [0.008, 0.05, 0.004]
    rotation: [0, 0, -8]
    color: silver
    material: metal
  blade_b:
    shape: box
    size: [0.012, 0.1, 0.003]
    position: [-0.008, 0.05, 0.0015]
    rotation: [0, 0, 8]
    color: silver
    material: metal
  ring_a:
    shape: torus
    radius: 0.017
    tube: 0.005
    position: [0.02, -0.02, 0.004]
    rotation: [90, 0, 0]
    color: handle
    material: plastic
  ring_b:
    shape: torus
    radius: 0.017
    tube: 0.005
    position: [-0.02, -0.02, 0.004]
    rotation: [90, 0, 0]
    color: handle
    material: plastic
colors: {handle: orange}
instances:
  - {}
  - colors: {handle: black}
    scale: [1.2, 1.3, 1.0]
