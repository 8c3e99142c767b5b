# Held-out test set for apprentice's NLU (Rasa NLU training-data format 3.1). NEVER trained on:
# `apprentice nlu test` scores intent accuracy and entity exact-match here. Phrasings and object
# names differ from nlu.yml on purpose, so the scores measure generalisation, not recall.
# Entity-taking intents (request_learn, reject, confirm, forget) without an inline [..](object)
# mark are expected to yield no entity.
version: "3.1"
nlu:
- intent: recognize
  examples: |
    - What is this object?
    - whats that
    - wat's this thing
    - Could you tell me what I'm holding?
    - do you know what this thing is
    - what is it
    - Please recognise this.
    - tell me what you see in my hand
    - what do you call this
    - can you guess what this is
    - Which thing is this?
    - look what is this
    - can you tell me what I'm holding
    - could you say what this is
    - tell me what it is I'm holding

- intent: request_learn
  examples: |
    - This is a [bottle of ketchup](object).
    - this is a [frying pan](object)
    - That's my [reading glasses](object)
    - its a [measuring cup](object)
    - It is a [rubber duck](object).
    - learn the [cheese grater](object)
    - Call this a [dust pan](object)
    - this is called a [ladle](object)
    - this is a [trash can](object)
    - This is a [box of crayons](object) on the kitchen table
    - remember this is a [phone charger](object)
    - thats a [salt shaker](object)
    - here is a [jar of jam](object)
    - I'm holding a [computer mouse](object)
    - this is a [bag of rice](object)
    - please learn this, it's a [travel mug](object)
    - that's a [cup](object)
    - it is an [orange](object)
    - that's a [lemon](object)
    - it's a [pineapple](object)
    - that is an [avocado](object)
    - Okay, so, sorry, this is going to be a really long sentence, but bear with me, because I want to tell you everything about the thing I am holding up in front of your camera right now: this is a blue ceramic [coffee mug](object) that my grandmother bought for me at a little market in Lisbon about ten years ago, it has a chipped handle on one side, a faded painting of a lighthouse and some seagulls going all the way around it, a thin golden rim along the top that has mostly worn away after years of washing it by hand in the kitchen sink, and a small crack near the bottom that I keep meaning to glue but never do, and I drink my tea out of it every single morning before work, usually with a splash of milk and a spoonful of honey, and sometimes in the evening too when it is cold outside and I want something warm to hold while I read a book on the sofa next to the window, and even though my family keeps telling me that I should throw it away and buy a new one because of the crack and the chip, I really do not want to, because it reminds me of that trip and of my grandmother, who passed away a few years ago, and I think it is the one object in this whole house that I would save first if there was ever a fire, along with the old photo albums and the letters she wrote to me, so please do your best to remember it properly, look at it slowly from all sides and from above, take all the time you need, and do not mix it up with the plain white mugs in the cupboard that everybody else in the house uses for their coffee, and which all look exactly the same to me and to everyone.
    - this is a tall black metal [desk lamp](object) with a bendy neck

- intent: confirm
  examples: |
    - Yes, exactly.
    - yeah thats it
    - that is correct yes
    - yes, you're right
    - Yep, that's correct.
    - right on
    - sure is
    - that's it
    - yes it's a [frying pan](object)
    - yeah you got it right
    - Absolutely right.

- intent: reject
  examples: |
    - No, that's wrong.
    - nope not right
    - no that's incorrect
    - No, it's a [bottle opener](object)
    - no its [dish soap](object)
    - wrong it's a [measuring tape](object)
    - nah that is a [pot holder](object)
    - No, this is a [can of tuna](object)
    - No, it is not.
    - not correct
    - No, you are wrong, it's a [garlic press](object)
    - no it's not a spoon it's a [fork](object)
    - No, I said [apple](object)
    - no i said [tea kettle](object)
    - no, I meant the [whisk](object)
    - nope, I said [banana](object)
    - that's not what I said, I said [stapler](object)

- intent: forget
  examples: |
    - Forget the [cheese grater](object)
    - please forget about the [frying pan](object)
    - delete the [rubber duck](object)
    - remove [salt shaker](object) from your memory
    - erase the [ladle](object)
    - forget the [bag of rice](object)
    - unlearn the [dust pan](object)
    - I'd like you to forget the [phone charger](object)
    - forget what you know about the [travel mug](object)
    - forget that thing
    - Please erase the [jar of jam](object) from memory.

- intent: list_known
  examples: |
    - Which objects do you know?
    - what do you remember
    - list all the objects you have learned
    - what objects have you learned so far
    - How many objects have you learnt?
    - tell me the things you know
    - what things can you recognize
    - whats in your memory right now
    - What have you learned?
    - show me the objects you know
    - which things did i teach you

- intent: greet
  examples: |
    - Hi, robot!
    - hello robot how are you
    - hey there robot
    - good morning apprentice
    - hello hello
    - hi, nice to meet you
    - hey hey
    - evening
    - hi robot
    - Hello? Anybody home?

- intent: goodbye
  examples: |
    - Goodbye robot.
    - bye see you
    - see you tomorrow
    - good night robot
    - I'm leaving, bye
    - That's all, thanks, bye.
    - thanks, bye
    - thank you good night robot
    - great, thanks, see you
    - talk later
    - bye now
    - see you next time
    - ok goodbye

- intent: cancel
  examples: |
    - Stop that.
    - never mind that
    - cancel this
    - nevermind, stop
    - please stop
    - abort that
    - don't learn it
    - stop stop
    - wait, cancel
    - forget it, never mind

- intent: help
  examples: |
    - What can you do for me?
    - help me
    - how do I use this
    - how do i teach you
    - what am I supposed to say
    - I need some help
    - how does this robot work
    - what commands do you understand
    - Can you help?
    - what should i do

- intent: out_of_scope
  examples: |
    - what's the temperature outside
    - Tell me a story.
    - who is your creator's favourite singer
    - play the radio
    - how far is the moon
    - do you dream
    - make me a sandwich
    - what day is it today
    - I like turtles
    - how do you spell necessary
    - open the window
    - qwerty uiop

- intent: thanks
  examples: |
    - thank you
    - thank you so much
    - thanks a lot robot
    - Thanks so much, robot!
    - cheers, thanks
    - thanks for your help
    - thank you, that was great
    - great, many thanks
    - ta very much
    - oh thank you
    - thanks robot

- intent: forget_all
  examples: |
    - forget everything
    - please forget everything you know
    - erase your whole memory
    - forget all the objects
    - delete everything you learned
    - wipe all your memories
    - clear your memory
    - forget all of them
    - reset your memory
    - forget everything you have learned so far
    - please delete all objects
