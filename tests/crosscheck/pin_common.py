"""What the Pinocchio cross-check scripts share."""
import numpy as np


def to_pin(model, theta):
    """Pinocchio's configuration for chasles' joint values `theta`: a continuous joint
    is (cos θ, sin θ) in Pinocchio (nq = 2), one angle in chasles."""
    q = []
    for i in range(1, model.njoints):
        t = theta[i - 1]
        q += [np.cos(t), np.sin(t)] if model.joints[i].nq == 2 else [t]
    return np.array(q)
