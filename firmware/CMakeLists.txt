# firmware/: the vehicle application (auv-fw).
