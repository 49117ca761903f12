"""Multi-object tracking task (seed nisd): sequences, the decision environment, the Q policy with the fusion
score, the outside ByteTrack reference, TrackEval metrics and the ``python -m tracking_rl.mot_evaluate`` app."""
