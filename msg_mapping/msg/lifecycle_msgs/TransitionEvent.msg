# Published on ~/transition_event at each half of a transition; timestamp in ns.
uint64 timestamp
Transition transition
State start_state
State goal_state
