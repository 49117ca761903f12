# @package _global_
# recipe_off=none: the recipe whole (the ablation's baseline row)
