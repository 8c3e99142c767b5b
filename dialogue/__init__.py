"""The dialogue manager: states, templates and scripted dialogues (plain library, no transport)."""
