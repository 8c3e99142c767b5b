# The two sample dialogues of Part et al., Sec. V-A, verbatim.
dialogues:
  - name: paper V-A 1, wrong recognition is corrected
    settings: {open_set: false}
    knowledge: [shampoo]
    camera: synthetic:laundry_detergent
    turns:
      - user: What is this?
        robot: It's a shampoo.
      - user: No, it's laundry detergent.
        robot: Did you say laundry detergent?
      - user: "Yes."
        robot: Ok, could you show me the laundry detergent?
      - robot: I finished learning the laundry detergent.
    expect:
      knowledge: [shampoo, laundry detergent]
      state: idle

  - name: paper V-A 2, wrong entity is clarified
    camera: synthetic:soda_can
    turns:
      - user: This is a soda can.
        nlu: {intent: request_learn, entity: soda}   # the paper's spaCy tagged "can" as a verb
        robot: Did you say soda?
      - user: "No."
        robot: Ohh, I see... Could you say just the name of the object again please?
      - user: Soda can.
        robot: Did you say soda can?
      - user: "Yes."
        robot: Ok, could you show me the soda can?
      - robot: I finished learning the soda can.
    expect:
      knowledge: [soda can]
      state: idle
