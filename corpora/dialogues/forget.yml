# Forgetting, always with confirmation; listing what is known.
dialogues:
  - name: an object is forgotten after confirmation
    knowledge: [apple, banana]
    turns:
      - user: Forget the apple.
        robot: Do you want me to forget the apple?
      - user: "Yes."
        robot: Ok, I forgot the apple.
      - user: What objects do you know?
        robot: I know the banana.
    expect: {knowledge: [banana], state: idle}

  - name: forgetting is declined
    knowledge: [apple, banana]
    turns:
      - user: Forget the banana.
        robot: Do you want me to forget the banana?
      - user: "No."
        robot: Ok, I will keep the banana.
      - user: What do you know?
        robot: I know the apple and the banana.
    expect: {knowledge: [apple, banana]}

  - name: forgetting something unknown
    knowledge: [apple]
    turns:
      - user: Forget the tea kettle.
        robot: I don't know anything called tea kettle.
    expect: {knowledge: [apple]}

  - name: forgetting without saying what
    knowledge: [apple]
    turns:
      - user: Please forget.
        robot: Which object should I forget?
    expect: {knowledge: [apple]}

  - name: an unanswered forget keeps the object
    knowledge: [sponge]
    turns:
      - user: Forget the sponge.
        robot: Do you want me to forget the sponge?
      - wait: 25
        robot: I didn't get an answer, so I kept the sponge.
    expect: {knowledge: [sponge], state: idle}

  - name: nothing known yet
    turns:
      - user: What objects do you know?
        robot: I don't know any objects yet.
