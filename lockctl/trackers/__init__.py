"""Trackers: the seven OpenCV built-ins, the protocol and the plugin registry."""
