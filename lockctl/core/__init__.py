"""The lock's pure core: LockCore, the tracker step, failure checks, PI control."""
