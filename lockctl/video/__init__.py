"""Live video input: sources, RTP, the jitter buffer."""
