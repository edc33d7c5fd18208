# hal/: the only code that calls the OS (CAN buses, clocks, real-time set-up) and the wire codec.
