"""recipe_off=NAME (conf/recipe_off/) switches exactly one part of experiment=ibvs_ppo_recipe off and says so in
`ablation`; recipe_off=none is the recipe itself (the ablation's baseline row)."""
from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from tests.configs import leaves
from tracking_rl.experiment.validate import validate



def changed(compose, option):
    base = leaves(OmegaConf.to_container(compose("experiment=ibvs_ppo_recipe"), resolve=True))
    cut = leaves(OmegaConf.to_container(compose("experiment=ibvs_ppo_recipe", f"+recipe_off={option}"),
                                        resolve=True))
    assert base.keys() == cut.keys()
    return {k: (base[k], cut[k]) for k in base if base[k] != cut[k]}


@pytest.mark.parametrize("option, expected", [
    ("none", {}),
    ("found_altitude", {"ablation": (None, "found_altitude"), "task.state_found": (True, False),
                        "task.state_altitude": (True, False)}),
    ("history", {"ablation": (None, "history"), "task.history": (4, 0)}),
    ("privileged_critic", {"ablation": (None, "privileged_critic"), "algo.privileged_critic": (True, False)}),
    ("normalize_obs", {"ablation": (None, "normalize_obs"), "algo.normalize_obs": (True, False)}),
])
def test_each_recipe_off_switches_off_one_part_of_the_recipe(compose, option, expected):
    assert changed(compose, option) == expected
    validate(compose("experiment=ibvs_ppo_recipe", f"+recipe_off={option}"))


def test_the_ablation_is_the_recipe_at_half_its_budget(compose):
    """experiment=ibvs_ppo_ablation's job recipe_off=none differs from the recipe only in its budget, its
    validation and checkpoint interval and the report's columns."""
    recipe = leaves(OmegaConf.to_container(compose("experiment=ibvs_ppo_recipe"), resolve=True))
    ablation = leaves(OmegaConf.to_container(compose("experiment=ibvs_ppo_ablation"), resolve=True))
    assert {k: (recipe[k], ablation[k]) for k in recipe if recipe[k] != ablation[k]} == {
        "collector.total_frames": (13_107_200, 6_553_600), "eval.every_frames": (655_360, 327_680),
        "checkpointing.every_frames": (655_360, 327_680),
        "report.group_by": (recipe["report.group_by"], ["preset", "policy|algo.name", "ablation"])}
