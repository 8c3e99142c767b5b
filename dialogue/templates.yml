# Everything the robot says. Defaults use the wording of Part et al., Sec. V-A, where the paper has one.
# Slots: {label} the object's name, {a_label} with its article ("a mug", "an apple"), {known}/{a_known}
# a known label, {labels} a spoken list, {count}/{total} view counts, {component} a component's name.
# An empty string means the robot stays silent at that point.

# recognition
recognised: "It's {a_label}."
recognised_unsure: "I think it's {a_label}?"
unknown_object: "I don't know this object. What is it?"
feedback_thanks: "Great!"
what_is_it_then: "Oh, what is it then?"
looking: ""

# labels
did_you_say: "Did you say {label}?"
ask_name_again: "Ohh, I see... Could you say just the name of the object again please?"
ask_name: "What is the name of the object?"
name_attempts_exhausted: "Sorry, I can't get the name right. Let's try again later."
same_as_known: "Is {a_label} the same as the {known}?"
alias_merged: "Ok, I will remember that {a_label} is the same as the {known}."
alias_declined: "Ok, {a_label} is something new for me."

# a name that looks wrong: the object is recognised, surely, as another known one
name_looks_wrong: "I thought this was the {known}. Is it really {a_label}?"
not_learned: "Ok, I won't learn it as {a_label}."
doubt_timeout: "I didn't get an answer, so I didn't learn the {label}."

# learning
show_me: "Ok, could you show me the {label}?"
finished_learning: "I finished learning the {label}."
object_lost: "I lost sight of the {label}. Could you show it to me again?"
object_back: ""
learned_partially: "I could only see the {label} for a while, so I learned it from {count} views."
learning_abandoned: "I couldn't see the {label} long enough, so I stopped learning it."
still_learning: "I'm still learning the {label}. Keep moving it slowly, or say cancel to stop."

# perception
no_object: "I can't see any object. Please put it on the table in front of me."
several_objects: "I can see several objects. Please pick up the one you mean and move it a little."
still_several: "I still can't tell which object you mean. Please move just that one."
object_gone: "I can't see the object any more."
views_timeout: "I couldn't get a good look at the object in time. Please hold it still in front of me."
still_looking: "I'm still looking at the object, one moment please."

# forgetting
confirm_forget: "Do you want me to forget the {label}?"
forgot: "Ok, I forgot the {label}."
kept: "Ok, I will keep the {label}."
forget_unknown: "I don't know anything called {label}."
forget_which: "Which object should I forget?"
confirm_forget_all: "Do you want me to forget everything I know?"
forgot_all: "Ok, I forgot everything."
kept_all: "Ok, I will keep everything I know."
forget_all_timeout: "I didn't get an answer, so I kept everything I know."

# knowledge
known_labels: "I know {labels}."
known_item: "the {label}"
known_item_aliases: "the {label} (also called {labels})"
known_nothing: "I don't know any objects yet."

# social
greet: "Hello! Show me an object and ask me what it is, or tell me its name."
goodbye: "Goodbye!"
you_are_welcome: "You're welcome!"
help: "You can show me an object and ask \"What is this?\", teach me with \"This is a mug\", ask what I know, or tell me to forget an object. Say cancel to stop."
cancelled: "Ok, I stopped."
nothing_to_cancel: "There is nothing to cancel."
rephrase: "Sorry, I didn't understand that. Could you say it another way?"
offer_help: "Sorry, I still didn't understand. You can show me an object and ask \"What is this?\", or tell me its name with \"This is a mug\"."
repeat: "Sorry, I didn't catch that. Could you repeat it please?"
not_now: "Sorry, I can't do that right now."
nothing_pending: "I'm not waiting for an answer. Show me an object and ask \"What is this?\", or tell me its name."
answer_please: "Please answer yes or no."

# time-outs (the robot says what happened)
answer_timeout: "I didn't get an answer, so let's leave it for now."
forget_timeout: "I didn't get an answer, so I kept the {label}."
choose_timeout: "I still don't know which object you mean, so let's leave it for now."

# components
component_down: "My {component} is not working right now."
component_back: "My {component} is working again."
component_unavailable: "Sorry, I can't do that right now: my {component} is not working."
internal_error: "Sorry, something went wrong. Let's start again."

# how components are named to the user
component_names:
  nlu: language understanding
  vision: vision
  camera: camera
  memory: memory
  speech: speech
