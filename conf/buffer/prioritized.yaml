# Proportional prioritized replay (Schaul et al., 2016): P(i) = p_i^alpha / sum_k p_k^alpha, p_i = |delta_i| + eps,
# importance weights w_i = (N P(i))^-beta used by the loss.
kind: prioritized
size: 200_000
alpha: 0.6
beta: 0.4
eps: 1.0e-6
