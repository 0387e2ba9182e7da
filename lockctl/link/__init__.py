"""The vehicle link: MAVLink to ArduSub, its state, parameters and preflight."""
