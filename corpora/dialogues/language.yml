# Issue 16 (language) and issue 12 (a name that looks wrong): corrections carrying a name, thanks,
# forgetting everything, the known objects with their aliases, a patient typed chat.
dialogues:
  - name: a correction carrying a name is taken at once
    camera: synthetic:apple
    turns:
      - user: This is a maple.
        robot: Did you say maple?
      - user: No, I said apple.
        robot: Did you say apple?
      - user: "Yes."
        robot:
          - Ok, could you show me the apple?
          - I finished learning the apple.
    expect: {knowledge: [apple], state: idle}

  - name: thanks is answered politely, and a pending question is asked again
    camera: synthetic:banana
    turns:
      - user: Thank you.
        robot: You're welcome!
      - user: This is a banana.
        robot: Did you say banana?
      - user: Thanks!
        robot:
          - You're welcome!
          - Did you say banana?
      - user: "Yes."
        robot:
          - Ok, could you show me the banana?
          - I finished learning the banana.
    expect: {knowledge: [banana], state: idle}

  - name: forgetting everything asks first and works on yes
    knowledge: [apple, banana]
    turns:
      - user: Forget everything.
        robot: Do you want me to forget everything I know?
      - user: "Yes."
        robot: Ok, I forgot everything.
      - user: What do you know?
        robot: I don't know any objects yet.
    expect: {knowledge: [], state: idle}

  - name: forgetting everything is declined or not answered
    knowledge: [apple, banana]
    turns:
      - user: Forget everything.
        robot: Do you want me to forget everything I know?
      - user: "No."
        robot: Ok, I will keep everything I know.
      - user: Forget everything.
        robot: Do you want me to forget everything I know?
      - wait: 25
        robot: I didn't get an answer, so I kept everything I know.
    expect: {knowledge: [apple, banana], state: idle}

  - name: the known objects are listed with their aliases
    knowledge: [mug, banana]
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
      - user: What do you know?
        robot: I know the banana and the mug (also called cup).
    expect: {knowledge: [banana, mug], aliases: {cup: mug}}

  - name: typed input waits longer for an answer
    settings: {typed_answer_timeout_s: 120}
    camera: synthetic:bowl
    turns:
      - user: This is a bowl.
        robot: Did you say bowl?
      - wait: 25
      - wait: 100
        robot: I didn't get an answer, so let's leave it for now.
    expect: {knowledge: [], state: idle}

  - name: a name that looks wrong is asked about, and learned on yes
    knowledge: [mug]
    camera: synthetic:mug
    turns:
      - user: This is a banana.
        robot: Did you say banana?
      - user: "Yes."
        robot:
          - Ok, could you show me the banana?
          - I thought this was the mug. Is it really a banana?
      - user: "Yes."
        robot: I finished learning the banana.
    expect: {knowledge: [banana, mug], state: idle}

  - name: a name that looks wrong is not learned on no
    knowledge: [mug]
    camera: synthetic:mug
    turns:
      - user: This is a banana.
        robot: Did you say banana?
      - user: "Yes."
        robot:
          - Ok, could you show me the banana?
          - I thought this was the mug. Is it really a banana?
      - user: "No."
        robot: Ok, I won't learn it as a banana.
      - user: What is this?
        robot: It's a mug.
    expect: {knowledge: [mug]}
