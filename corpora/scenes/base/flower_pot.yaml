id: flower_pot
description: a terracotta flower pot with soil
parts:
  pot:
    shape: lathe
    profile: [[0, 0], [0.04, 0], [0.06, 0.1], [0.064, 0.1], [0.064, 0.115], [0.056, 0.115], [0.052, 0.1], [0, 0.1]]
    color: pot
    material: matte
  soil: {shape: cylinder, radius: 0.05, height: 0.004, position: [0, 0, 0.1], color: dark_wood, material: matte}
colors: {pot: orange}
instances:
  - {}
  - colors: {pot: grey}
    scale: [1.3, 1.3, 0.8]
