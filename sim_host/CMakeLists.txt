# sim_host/: the host plant simulator (auv-sim).
