id: toilet_roll
description: a roll of toilet paper standing up
parts:
  roll:
    shape: lathe
    profile: [[0.02, 0], [0.055, 0], [0.055, 0.1], [0.02, 0.1], [0.02, 0]]
    color: paper
    material: paper
    texture: [{pattern: stripes, axis: u, count: 40, width: 0.5, color: off_white}]
colors: {paper: white}
instances:
  - {}
  - colors: {paper: cream}
    scale: [0.8, 0.8, 1.0]
