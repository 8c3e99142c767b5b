# Recognition: known, unknown, unsure, nothing or several objects in front, the object lost.
dialogues:
  - name: a known object is recognised and confirmed
    knowledge: [mug]
    camera: synthetic:mug
    turns:
      - user: What is this?
        robot: It's a mug.
      - user: "Yes, that's right."
        robot: Great!
    expect: {knowledge: [mug], state: idle}

  - name: an unknown object is learned from the answer
    knowledge: [banana]
    camera: synthetic:apple
    turns:
      - user: What is this?
        robot: I don't know this object. What is it?
      - user: It's an apple.
        robot: Did you say apple?
      - user: "Yes."
        robot:
          - Ok, could you show me the apple?
          - I finished learning the apple.
      - user: What is this?
        robot: It's an apple.
    expect: {knowledge: [apple, banana], state: awaiting_feedback}

  - name: a robot that knows nothing asks for the name, a bare name is enough
    camera: synthetic:bowl
    turns:
      - user: What's this?
        robot: I don't know this object. What is it?
      - user: A bowl.
        robot: Did you say bowl?
      - user: "Yes."
        robot: Ok, could you show me the bowl?
      - robot: I finished learning the bowl.
    expect: {knowledge: [bowl]}

  - name: a recognition from another instance and session may be a question
    settings: {open_set: false}   # the real learner may call a new instance unknown; this is about feedback
    knowledge: [{label: mug, from: synthetic:mug/1@1}]
    camera: synthetic:mug/2@3
    turns:
      - user: What is this?
        robot: /(It's a mug\.|I think it's a mug\?)/
      - user: "Yes."
        robot: Great!
    expect: {knowledge: [mug]}

  - name: a rejected recognition without a name asks what it is
    settings: {open_set: false}   # the real learner may call a new instance unknown; this is about feedback
    knowledge: [apple]
    camera: synthetic:apple/2@2
    turns:
      - user: What is this?
        robot: /(It's an apple\.|I think it's an apple\?)/
      - user: "No."
        robot: Oh, what is it then?
      - user: Never mind.
        robot: Ok, I stopped.
    expect: {knowledge: [apple], state: idle}

  - name: nothing on the table
    knowledge: [mug]
    camera: synthetic:empty
    turns:
      - user: What is this?
        robot: I can't see any object. Please put it on the table in front of me.
    expect: {state: idle}

  - name: several objects, the user picks one
    knowledge: [laundry_detergent]
    camera: pcd:../shared/data/pcl/milk_cartoon_all_small_clorox.pcd
    turns:
      - user: What is this?
        robot: I can see several objects. Please pick up the one you mean and move it a little.
      - show: synthetic:laundry_detergent   # the others are taken away: the choice resolves itself
        robot: It's a laundry detergent.
      - user: Correct.
        robot: Great!
    expect: {knowledge: [laundry detergent], state: idle}

  - name: several objects, the user does not choose in time
    camera: pcd:../shared/data/pcl/milk_cartoon_all_small_clorox.pcd
    knowledge: [mug]
    turns:
      - user: What is this?
        robot: I can see several objects. Please pick up the one you mean and move it a little.
      - user: What is this?
        robot: I still can't tell which object you mean. Please move just that one.
      - user: This one.
        robot: I still can't tell which object you mean. Please move just that one.
      - wait: 25
        robot: I still don't know which object you mean, so let's leave it for now.
    expect: {state: idle}

  - name: the object is taken away while it is being recognised
    settings: {showing_frames: 8, recognise_views: 10}   # taken away before 10 views
    knowledge: [mug]
    camera: synthetic:mug
    turns:
      - user: What is this?
        robot: I can't see the object any more.
    expect: {state: idle}

  - name: a recognition nobody answers ends without a word
    # "It's a banana." is a statement, not a question: no "I didn't get an answer" after it.
    knowledge: [banana]
    camera: synthetic:banana
    turns:
      - user: What is this?
        robot: It's a banana.
      - wait: 25
    expect: {state: idle}
