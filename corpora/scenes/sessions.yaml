# The four recording sessions (as in Part et al.'s data): 2 locations x lighting.
# Lighting: direction is where the key light travels (world: z up, +y away from the robot);
# temperature in kelvin; intensity and ambient in linear units.
sessions:
  locations:
    living_room:
      description: low coffee table in the living room
      table:
        color: wood
        material: varnished_wood
        size: [1.2, 0.8]
        texture:
          - {pattern: stripes, axis: v, count: 36, width: 0.3, color: dark_wood}
          - {pattern: noise, scale: 30, amount: 0.25, seed: 4}
      wall: {color: beige, material: matte, distance: 1.5, texture: [{pattern: noise, scale: 60, amount: 0.06}]}
      floor:
        color: grey
        material: fabric
        depth: 0.5
        texture: [{pattern: noise, scale: 400, amount: 0.3, seed: 9}]
      camera: {height: 0.62, distance: 0.72}
    kitchen:
      description: kitchen table with a white laminate top
      table:
        color: off_white
        material: laminate
        size: [1.4, 0.9]
        texture: [{pattern: noise, scale: 250, amount: 0.08, seed: 2}]
      wall:
        color: light_blue
        material: ceramic
        distance: 1.2
        texture: [{pattern: checker, count_u: 60, count_v: 30, color: pale_blue}]
      floor:
        color: tan
        material: laminate
        depth: 0.75
        texture: [{pattern: checker, count_u: 20, count_v: 14, color: brown}]
      camera: {height: 0.5, distance: 0.62}
  lightings:
    sunlight:
      description: sunlight through the window, hard shadows
      direction: [0.8, 0.35, -0.55]
      temperature: 5200
      intensity: 2.2
      ambient: 0.35
      ambient_temperature: 8000
    natural:
      description: overcast daylight, soft
      direction: [-0.3, 0.5, -0.8]
      temperature: 6500
      intensity: 0.9
      ambient: 0.7
      ambient_temperature: 7500
    artificial:
      description: warm ceiling lamp
      direction: [0.15, -0.25, -1.0]
      temperature: 3000
      intensity: 1.0
      ambient: 0.35
      ambient_temperature: 3500
  list:
    1: {location: living_room, lighting: sunlight}
    2: {location: living_room, lighting: natural}
    3: {location: kitchen, lighting: artificial}
    4: {location: kitchen, lighting: natural}
