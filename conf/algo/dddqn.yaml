# Dueling Double DQN (seed nisd eq. 4-6): dueling V/A head + double estimate.
defaults: [_dqn, _self_]
name: dddqn
double: true
dueling: true
