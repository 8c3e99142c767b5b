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
    # The apple, not the shampoo of paper V-A 1: the two bottles look alike (open-set score 1.12-1.18
    # against the 1.05 cut-off, and two stray views in the shampoo's showing flip it), so the robot
    # may rightly doubt the name; this dialogue is about the alias question (apple: score >= 1.33).
    knowledge: [apple]
    camera: synthetic:laundry_detergent
    turns:
      - user: This is a laundry detergent.
        robot: Did you say laundry detergent?
      - user: "Yes."
        robot:
          - Ok, could you show me the laundry detergent?
          - I finished learning the laundry detergent.
    expect: {knowledge: [apple, laundry detergent]}

  - name: with similarity turned off a similar label is learned as new
    # Nobody asked whether a cup is the mug, and the learner takes the cup's views for the mug, so the
    # robot questions the name before learning it (issue 12); open_set false makes the simulation agree.
    settings: {similarity: false, open_set: false}
    knowledge: [mug]
    camera: synthetic:cup
    turns:
      - user: This is a cup.
        robot: Did you say cup?
      - user: "Yes."
        robot:
          - Ok, could you show me the cup?
          - I thought this was the mug. Is it really a cup?
      - user: "Yes."
        robot: I finished learning the cup.
    expect: {knowledge: [cup, mug]}
