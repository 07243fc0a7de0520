"""The studies: each computes one result from the model and the store, and stores it.

census, phase (Fig. 1), strategies (Fig. 2), walkers, gait (Fig. 3), rhythm, transfer,
conformance, bench; ``stats`` holds the intervals and tests they share (scipy).
"""
