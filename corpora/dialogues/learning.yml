# Teaching: directly, with the object lost, with nothing shown, cancelled, with several objects.
dialogues:
  - name: an object is taught directly and then recognised
    camera: synthetic:banana
    turns:
      - user: This is a banana.
        robot: Did you say banana?
      - user: "Yes."
        robot: Ok, could you show me the banana?
      - robot: I finished learning the banana.
      - user: What is this?
        robot: It's a banana.
      - user: "Yes."
        robot: Great!
    expect: {knowledge: [banana], state: idle}

  - name: the object is lost during learning and shown again, keeping the views
    settings: {showing_frames: 25}   # each showing ends after 25 frames: fewer than 30 views
    camera: synthetic:sponge
    turns:
      - user: This is a sponge.
        robot: Did you say sponge?
      - user: "Yes."
        robot:
          - Ok, could you show me the sponge?
          - I lost sight of the sponge. Could you show it to me again?
      - show: synthetic:sponge
        robot: I finished learning the sponge.
    expect: {knowledge: [sponge], state: idle}

  - name: the lost object does not come back, enough views were kept
    settings: {showing_frames: 20, min_learn_views: 8}
    camera: synthetic:plate
    turns:
      - user: This is a plate.
        robot: Did you say plate?
      - user: "Yes."
        robot:
          - Ok, could you show me the plate?
          - I lost sight of the plate. Could you show it to me again?
      - show: synthetic:empty
      - wait: 20
        robot: /I could only see the plate for a while, so I learned it from \d+ views\./
    expect: {knowledge: [plate], state: idle}

  - name: nothing is shown to learn from
    camera: synthetic:empty
    turns:
      - user: This is a stapler.
        robot: Did you say stapler?
      - user: "Yes."
        robot: Ok, could you show me the stapler?
      - wait: 35
        robot: I couldn't see the stapler long enough, so I stopped learning it.
    expect: {knowledge: [], state: idle}

  - name: the object is shown late, within the time-out
    camera: synthetic:empty
    turns:
      - user: This is a laundry detergent.
        robot: Did you say laundry detergent?
      - user: "Yes."
        robot: Ok, could you show me the laundry detergent?
      - wait: 5
      - show: synthetic:laundry_detergent
        robot: I finished learning the laundry detergent.
    expect: {knowledge: [laundry detergent]}

  - name: learning is cancelled
    camera: synthetic:empty
    turns:
      - user: This is a water bottle.
        robot: Did you say water bottle?
      - user: "Yes."
        robot: Ok, could you show me the water bottle?
      - user: Cancel.
        robot: Ok, I stopped.
    expect: {knowledge: [], state: idle}

  - name: several objects while learning, the user picks one up
    camera: pcd:../shared/data/pcl/milk_cartoon_all_small_clorox.pcd
    turns:
      - user: This is a laundry detergent.
        robot: Did you say laundry detergent?
      - user: "Yes."
        robot:
          - Ok, could you show me the laundry detergent?
          - I can see several objects. Please pick up the one you mean and move it a little.
      - show: synthetic:laundry_detergent
        robot:
          - Ok, could you show me the laundry detergent?
          - I finished learning the laundry detergent.
    expect: {knowledge: [laundry detergent]}

  - name: a name is rejected too often
    camera: synthetic:box_of_cookies
    turns:
      - user: This is a box.
        robot: Did you say box?
      - user: "No."
        robot: Ohh, I see... Could you say just the name of the object again please?
      - user: Cookie.
        robot: Did you say cookie?
      - user: No, it's a box of cookies.
        robot: Did you say box of cookies?
      - user: "No."
        robot: Sorry, I can't get the name right. Let's try again later.
    expect: {knowledge: [], state: idle}

  - name: a label that is not confirmed in time
    camera: synthetic:cereal_box
    turns:
      - user: This is a cereal box.
        robot: Did you say cereal box?
      - wait: 25
        robot: I didn't get an answer, so let's leave it for now.
    expect: {knowledge: [], state: idle}

  - name: saying goodbye while learning stops it
    camera: synthetic:empty
    turns:
      - user: This is a cup.
        robot: Did you say cup?
      - user: "Yes."
        robot: Ok, could you show me the cup?
      - user: Goodbye.
        robot: Goodbye!
    expect: {knowledge: [], state: idle}
