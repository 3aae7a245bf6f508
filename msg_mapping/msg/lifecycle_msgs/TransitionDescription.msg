# One transition a state offers (~/get_available_transitions).
Transition transition
State start_state
State goal_state
