# Greetings, help, goodbye, cancel, out-of-scope input, speech-recognition confidence.
dialogues:
  - name: greeting, help and goodbye
    turns:
      - user: Hello!
        robot: Hello! Show me an object and ask me what it is, or tell me its name.
      - user: What can you do?
        robot: /You can show me an object and ask "What is this\?".*Say cancel to stop\./
      - user: Goodbye.
        robot: Goodbye!
    expect: {state: idle}

  - name: out-of-scope input is rephrased, then help is offered
    turns:
      - user: What is the capital of France?
        robot: Sorry, I didn't understand that. Could you say it another way?
      - user: Tell me about the weather.
        robot: Sorry, I didn't understand that. Could you say it another way?
      - user: Sing me a song.
        robot: /Sorry, I still didn't understand\. You can show me an object.*/
    expect: {state: idle}

  - name: help during a question asks the question again
    camera: synthetic:bowl
    turns:
      - user: This is a bowl.
        robot: Did you say bowl?
      - user: Help!
        robot:
          - /You can show me an object.*/
          - Did you say bowl?
      - user: "Yes."
        robot:
          - Ok, could you show me the bowl?
          - I finished learning the bowl.
    expect: {knowledge: [bowl]}

  - name: nothing to cancel, nothing asked
    turns:
      - user: Cancel.
        robot: There is nothing to cancel.
      - user: "Yes."
        robot: I'm not waiting for an answer. Show me an object and ask "What is this?", or tell me its name.
    expect: {state: idle}

  - name: a badly heard utterance is asked again
    knowledge: [mug]
    camera: synthetic:mug
    turns:
      - user: What is this?
        confidence: 0.2
        robot: Sorry, I didn't catch that. Could you repeat it please?
      - user: What is this?
        confidence: 0.9
        robot: It's a mug.
    expect: {state: awaiting_feedback}
