# Labels similar to a known one (Sec. V-C): word-embedding similarity, merged as an alias on agreement.
dialogues:
  - name: a similar label is merged as an alias
    knowledge: [mug]
    camera: synthetic:cup
    turns:
      - user: This is a cup.
        robot: Did you say cup?
      - user: "Yes."
        robot: Is a cup the same as the mug?
      - user: "Yes."
        robot:
          - Ok, I will remember that a cup is the same as the mug.
          - Ok, could you show me the mug?
          - I finished learning the mug.
    expect:
      knowledge: [mug]
      aliases: {cup: mug}

  - name: a similar label is kept apart
    knowledge: [mug]
    camera: synthetic:cup
    turns:
      - user: This is a cup.
        robot: Did you say cup?
      - user: "Yes."
        robot: Is a cup the same as the mug?
      - user: "No."
        robot:
          - Ok, a cup is something new for me.
          - Ok, could you show me the cup?
          - I finished learning the cup.
    expect:
      knowledge: [cup, mug]
      aliases: {}

  - name: the alias question is not answered
    knowledge: [mug]
    camera: synthetic:cup
    turns:
      - user: This is a cup.
        robot: Did you say cup?
      - user: "Yes."
        robot: Is a cup the same as the mug?
      - wait: 25
        robot: I didn't get an answer, so let's leave it for now.
    expect: {knowledge: [mug], aliases: {}}

  - name: a dissimilar label is not asked about
    knowledge: [shampoo]
    camera: synthetic:laundry_detergent
    turns:
      - user: This is a laundry detergent.
        robot: Did you say laundry detergent?
      - user: "Yes."
        robot:
          - Ok, could you show me the laundry detergent?
          - I finished learning the laundry detergent.
    expect: {knowledge: [laundry detergent, shampoo]}

  - name: with similarity turned off a similar label is learned as new
    settings: {similarity: false}
    knowledge: [mug]
    camera: synthetic:cup
    turns:
      - user: This is a cup.
        robot: Did you say cup?
      - user: "Yes."
        robot:
          - Ok, could you show me the cup?
          - I finished learning the cup.
    expect: {knowledge: [cup, mug]}
