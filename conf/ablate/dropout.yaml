# @package _global_
# ablate=dropout: no burst dropouts (the Gilbert-Elliott channel stays in its good state)
ablation: dropout
sensing:
  dropout:
    p_enter: 0.0
