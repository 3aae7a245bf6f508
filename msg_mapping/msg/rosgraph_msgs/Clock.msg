# Simulated time, published on /clock when use_sim_time is in effect.
builtin_interfaces/Time clock
