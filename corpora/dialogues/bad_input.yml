# Input no robot should choke on: empty, emoji, control characters, junk entities, forced odd NLU results.
dialogues:
  - name: empty and junk utterances
    turns:
      - user: ""
        robot: Sorry, I didn't catch that. Could you repeat it please?
      - user: "🤖🤖🤖"
        robot: Sorry, I didn't understand that. Could you say it another way?
      - user: "\u0007\u0000???"
        robot: Sorry, I didn't understand that. Could you say it another way?
    expect: {state: idle}

  - name: a learn request whose entity is only punctuation asks for the name
    camera: synthetic:orange
    turns:
      - user: This is a ...
        nlu: {intent: request_learn, entity: "..."}
        robot: What is the name of the object?
      - user: Orange.
        robot: Did you say orange?
      - user: "Yes."
        robot:
          - Ok, could you show me the orange?
          - I finished learning the orange.
    expect: {knowledge: [orange]}

  - name: a fallback intent while learning is answered politely
    camera: synthetic:empty
    turns:
      - user: This is a toothbrush.
        robot: Did you say toothbrush?
      - user: "Yes."
        robot: Ok, could you show me the toothbrush?
      - user: What is this?
        robot: I'm still learning the toothbrush. Keep moving it slowly, or say cancel to stop.
      - user: "asdf qwerty"
        nlu: {intent: nlu_fallback}
        robot: Sorry, I didn't understand that. Could you say it another way?
      - show: synthetic:toothbrush
        robot: I finished learning the toothbrush.
    expect: {knowledge: [toothbrush], state: idle}
