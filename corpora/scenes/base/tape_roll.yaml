id: tape_roll
description: a roll of adhesive tape lying flat
parts:
  roll:
    shape: lathe
    profile: [[0.03, 0], [0.045, 0], [0.045, 0.025], [0.03, 0.025], [0.03, 0]]
    color: tape
    material: glossy
colors: {tape: silver}
instances:
  - {}
  - colors: {tape: tan}
    scale: [1.2, 1.2, 1.0]
