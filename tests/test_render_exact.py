"""Pixel-exact regression test of ``RenderTransform``: the image, the instance map and the visible fractions of a
fixed set of scenes must match, bit for bit, the output of the renderer before its optimisation (issue 13).

The scenes are stored in ``tests/fixtures/render_exact_scenes.pt`` (the renderer's input keys, ``R``, ``K``,
``width``, ``height``), so the test checks the renderer alone and does not move when the simulator changes. They were
made from ``envs.uav_env.UAVTrackingEnv`` by :func:`make_scenes` (fixed seeds; 128x128 and 640x480; no occluders
and 3 discs on the target's path; 1 and 10 targets; frames at steps 0, 20, 40, 60, hovering then random actions)
plus two derived scenes: every other frame seen from 500 m away (nothing drawn there) and a scene without any
``occluders`` keys. Each scene is rendered with :data:`CONFIGS` (texture / flat background, noise on / off, target
stripes on / off, no brightness jitter, other texture count, jitter and noise) with the noise generator seeded 7.

:data:`DIGESTS` holds the first 16 hex digits of the sha256 of ``pixels`` (as ``[B, H, W, 3]``, C order),
``("truth", "instance_map")`` and ``("truth", "visible")`` (float32), recorded from the renderer as it was
before the optimisation (per-frame Python loop, coverage-mask pixel counting). A deliberate change of the rendered
output must update them (and say so).

Beside the digests: the batched geometry against the torch functions it reimplements (``footprint_corners``,
``project``, ``polygon_area``, ``inset_polygon``, the way the renderer used them) on random inputs, tilted cameras
included, bit for bit; each way of counting pixels (one histogram per frame, counts per target box) alone; and
frames independent of their batch.
"""
import hashlib
import itertools
from pathlib import Path

import numpy as np
import pytest
import torch
from tensordict import TensorDict

import tracking_rl.transforms.render as render_mod
from tracking_rl.geometry.camera import Camera, footprint_corners, project
from tracking_rl.transforms.render import RenderTransform, inset_polygon, polygon_area

SCENES = Path(__file__).parent / "fixtures" / "render_exact_scenes.pt"
CONFIGS = [{"background": bg, "noise_std": ns, "target_texture": tt}
           for bg, ns, tt in itertools.product(["texture", "flat"], [0.0, 4.0], [True, False])]
CONFIGS += [{"brightness_jitter": 0.0}, {"num_textures": 3, "brightness_jitter": 0.35, "noise_std": 9.0}]
OCC = {"num": 3, "radius": [0.8, 1.5], "height": [1.0, 2.5], "placement": "path", "path_time": [2.0, 13.0],
       "lateral": 1.0}

DIGESTS = {
    "128x128_occ0_t1/c0": ('d81fd0cbb31a2952', '83c73ceed4a503ac', 'f2cfe6df4ad997a7'),
    "128x128_occ0_t1/c1": ('46d1638b30237b4b', '83c73ceed4a503ac', 'f2cfe6df4ad997a7'),
    "128x128_occ0_t1/c2": ('e1aa5d6b237f6ba5', '83c73ceed4a503ac', 'f2cfe6df4ad997a7'),
    "128x128_occ0_t1/c3": ('eb3c5bc3ec34d911', '83c73ceed4a503ac', 'f2cfe6df4ad997a7'),
    "128x128_occ0_t1/c4": ('a4efdc26aa06487b', '83c73ceed4a503ac', 'f2cfe6df4ad997a7'),
    "128x128_occ0_t1/c5": ('b45b106910e2a550', '83c73ceed4a503ac', 'f2cfe6df4ad997a7'),
    "128x128_occ0_t1/c6": ('98008b6719907c7e', '83c73ceed4a503ac', 'f2cfe6df4ad997a7'),
    "128x128_occ0_t1/c7": ('9aa365f99c3e776e', '83c73ceed4a503ac', 'f2cfe6df4ad997a7'),
    "128x128_occ0_t1/c8": ('8d307bbd7441d9b1', '83c73ceed4a503ac', 'f2cfe6df4ad997a7'),
    "128x128_occ0_t1/c9": ('57179a6c2569f611', '83c73ceed4a503ac', 'f2cfe6df4ad997a7'),
    "128x128_occ0_t10/c0": ('6b66240ecad2f325', '05ab0e0f82b60fa7', 'dff8672c1fd6c9b9'),
    "128x128_occ0_t10/c1": ('7c0d7d1c05ae49ff', '05ab0e0f82b60fa7', 'dff8672c1fd6c9b9'),
    "128x128_occ0_t10/c2": ('83d7afd61818c4e0', '05ab0e0f82b60fa7', 'dff8672c1fd6c9b9'),
    "128x128_occ0_t10/c3": ('d1181f9f6134bbec', '05ab0e0f82b60fa7', 'dff8672c1fd6c9b9'),
    "128x128_occ0_t10/c4": ('28a32e2d5102577f', '05ab0e0f82b60fa7', 'dff8672c1fd6c9b9'),
    "128x128_occ0_t10/c5": ('9b0dc4b15a24509a', '05ab0e0f82b60fa7', 'dff8672c1fd6c9b9'),
    "128x128_occ0_t10/c6": ('eda1f95ec8ecf8d5', '05ab0e0f82b60fa7', 'dff8672c1fd6c9b9'),
    "128x128_occ0_t10/c7": ('9b9db02aebe8cc60', '05ab0e0f82b60fa7', 'dff8672c1fd6c9b9'),
    "128x128_occ0_t10/c8": ('0c4efd545095d2bd', '05ab0e0f82b60fa7', 'dff8672c1fd6c9b9'),
    "128x128_occ0_t10/c9": ('ebbdb05d02210a47', '05ab0e0f82b60fa7', 'dff8672c1fd6c9b9'),
    "128x128_occ3_t1/c0": ('7bd020966b306ac6', '3207b51c0c74e1b0', '01a0c2fcdaba034d'),
    "128x128_occ3_t1/c1": ('354dc53f7a6d5637', '3207b51c0c74e1b0', '01a0c2fcdaba034d'),
    "128x128_occ3_t1/c2": ('88db82b084e09d75', '3207b51c0c74e1b0', '01a0c2fcdaba034d'),
    "128x128_occ3_t1/c3": ('b7c827b78cfe288c', '3207b51c0c74e1b0', '01a0c2fcdaba034d'),
    "128x128_occ3_t1/c4": ('0152b5135f2edccd', '3207b51c0c74e1b0', '01a0c2fcdaba034d'),
    "128x128_occ3_t1/c5": ('cf40c9e55fb44d4c', '3207b51c0c74e1b0', '01a0c2fcdaba034d'),
    "128x128_occ3_t1/c6": ('d90713093245330c', '3207b51c0c74e1b0', '01a0c2fcdaba034d'),
    "128x128_occ3_t1/c7": ('ce96d907e2aebd92', '3207b51c0c74e1b0', '01a0c2fcdaba034d'),
    "128x128_occ3_t1/c8": ('5fec450186956274', '3207b51c0c74e1b0', '01a0c2fcdaba034d'),
    "128x128_occ3_t1/c9": ('65172cd9f6ce35f4', '3207b51c0c74e1b0', '01a0c2fcdaba034d'),
    "128x128_occ3_t10/c0": ('727df34cf3fb09ed', '79e6676d40837c60', '7321474385e4d6e3'),
    "128x128_occ3_t10/c1": ('21b28530ce6f6da3', '79e6676d40837c60', '7321474385e4d6e3'),
    "128x128_occ3_t10/c2": ('abb08512bd266dbc', '79e6676d40837c60', '7321474385e4d6e3'),
    "128x128_occ3_t10/c3": ('8ae0c0291e42c648', '79e6676d40837c60', '7321474385e4d6e3'),
    "128x128_occ3_t10/c4": ('3d864f36a7fbcd22', '79e6676d40837c60', '7321474385e4d6e3'),
    "128x128_occ3_t10/c5": ('ec8a3018367b0fc5', '79e6676d40837c60', '7321474385e4d6e3'),
    "128x128_occ3_t10/c6": ('18003e37ac2727bf', '79e6676d40837c60', '7321474385e4d6e3'),
    "128x128_occ3_t10/c7": ('e16ccd3cce389751', '79e6676d40837c60', '7321474385e4d6e3'),
    "128x128_occ3_t10/c8": ('74f1646512d1ec14', '79e6676d40837c60', '7321474385e4d6e3'),
    "128x128_occ3_t10/c9": ('38a6eda0528d0d72', '79e6676d40837c60', '7321474385e4d6e3'),
    "640x480_occ0_t1/c0": ('451909ae5f0b7852', '711f003530f4cd57', 'a3775b39dab19cbb'),
    "640x480_occ0_t1/c1": ('835b50746c3c248b', '711f003530f4cd57', 'a3775b39dab19cbb'),
    "640x480_occ0_t1/c2": ('1e2ee6b695e7790f', '711f003530f4cd57', 'a3775b39dab19cbb'),
    "640x480_occ0_t1/c3": ('76313d71d3b1cc12', '711f003530f4cd57', 'a3775b39dab19cbb'),
    "640x480_occ0_t1/c4": ('90517d8eb7d0d2c6', '711f003530f4cd57', 'a3775b39dab19cbb'),
    "640x480_occ0_t1/c5": ('31d38fab308bf36f', '711f003530f4cd57', 'a3775b39dab19cbb'),
    "640x480_occ0_t1/c6": ('a400fffdb1eea079', '711f003530f4cd57', 'a3775b39dab19cbb'),
    "640x480_occ0_t1/c7": ('54b9ebe2b779aaa1', '711f003530f4cd57', 'a3775b39dab19cbb'),
    "640x480_occ0_t1/c8": ('57f111534cd27f91', '711f003530f4cd57', 'a3775b39dab19cbb'),
    "640x480_occ0_t1/c9": ('acf017228ec8bf79', '711f003530f4cd57', 'a3775b39dab19cbb'),
    "640x480_occ0_t10/c0": ('8350b12ab2ece786', '5d20de7cc3c7e979', '87d1b22bae5dc0e5'),
    "640x480_occ0_t10/c1": ('04ffe85d6ef9d70d', '5d20de7cc3c7e979', '87d1b22bae5dc0e5'),
    "640x480_occ0_t10/c2": ('1616648068160f1e', '5d20de7cc3c7e979', '87d1b22bae5dc0e5'),
    "640x480_occ0_t10/c3": ('d4517d785e6ced22', '5d20de7cc3c7e979', '87d1b22bae5dc0e5'),
    "640x480_occ0_t10/c4": ('0149a27049d17c2c', '5d20de7cc3c7e979', '87d1b22bae5dc0e5'),
    "640x480_occ0_t10/c5": ('8d2ff8be5b7ef47b', '5d20de7cc3c7e979', '87d1b22bae5dc0e5'),
    "640x480_occ0_t10/c6": ('98d1a98ec509408b', '5d20de7cc3c7e979', '87d1b22bae5dc0e5'),
    "640x480_occ0_t10/c7": ('323d66a8a0eb15ab', '5d20de7cc3c7e979', '87d1b22bae5dc0e5'),
    "640x480_occ0_t10/c8": ('519829893e858103', '5d20de7cc3c7e979', '87d1b22bae5dc0e5'),
    "640x480_occ0_t10/c9": ('6a20d4e49f663cf6', '5d20de7cc3c7e979', '87d1b22bae5dc0e5'),
    "640x480_occ3_t1/c0": ('bbf5f48aa1e8a51a', 'b30ff1d480ba841d', 'eb5ba3306c28fa15'),
    "640x480_occ3_t1/c1": ('c340ad1205b0a503', 'b30ff1d480ba841d', 'eb5ba3306c28fa15'),
    "640x480_occ3_t1/c2": ('db96c2bc2fb58642', 'b30ff1d480ba841d', 'eb5ba3306c28fa15'),
    "640x480_occ3_t1/c3": ('fdbdeca7184691d2', 'b30ff1d480ba841d', 'eb5ba3306c28fa15'),
    "640x480_occ3_t1/c4": ('d45bfe93e9748718', 'b30ff1d480ba841d', 'eb5ba3306c28fa15'),
    "640x480_occ3_t1/c5": ('8a2ab35cedc8370a', 'b30ff1d480ba841d', 'eb5ba3306c28fa15'),
    "640x480_occ3_t1/c6": ('5fe51ddedff6a3f8', 'b30ff1d480ba841d', 'eb5ba3306c28fa15'),
    "640x480_occ3_t1/c7": ('5a1ebcb3a8dfaf92', 'b30ff1d480ba841d', 'eb5ba3306c28fa15'),
    "640x480_occ3_t1/c8": ('926b823dd03ef520', 'b30ff1d480ba841d', 'eb5ba3306c28fa15'),
    "640x480_occ3_t1/c9": ('0c73c69778db832d', 'b30ff1d480ba841d', 'eb5ba3306c28fa15'),
    "640x480_occ3_t10/c0": ('3a2813adbec63876', 'd719a50c9d463465', '1fe63dd8fdc361fc'),
    "640x480_occ3_t10/c1": ('6e385361cdd093b9', 'd719a50c9d463465', '1fe63dd8fdc361fc'),
    "640x480_occ3_t10/c2": ('a40077e6aaba6039', 'd719a50c9d463465', '1fe63dd8fdc361fc'),
    "640x480_occ3_t10/c3": ('e3b2d16da1e0f225', 'd719a50c9d463465', '1fe63dd8fdc361fc'),
    "640x480_occ3_t10/c4": ('dfa5546d0f6ded42', 'd719a50c9d463465', '1fe63dd8fdc361fc'),
    "640x480_occ3_t10/c5": ('d2d7c4392171b55d', 'd719a50c9d463465', '1fe63dd8fdc361fc'),
    "640x480_occ3_t10/c6": ('e6fb632afe6643da', 'd719a50c9d463465', '1fe63dd8fdc361fc'),
    "640x480_occ3_t10/c7": ('b23fe2972193cef6', 'd719a50c9d463465', '1fe63dd8fdc361fc'),
    "640x480_occ3_t10/c8": ('7d8c6bf7abbf94c0', 'd719a50c9d463465', '1fe63dd8fdc361fc'),
    "640x480_occ3_t10/c9": ('2c76443fb4c3cde1', 'd719a50c9d463465', '1fe63dd8fdc361fc'),
    "128x128_occ3_t10_halfempty/c0": ('e8dac41135d5a556', '0eb4e3f30a779e7d', '5d8a6fe3e4fea2a1'),
    "128x128_occ3_t10_halfempty/c1": ('1120a6a0bdfd22e9', '0eb4e3f30a779e7d', '5d8a6fe3e4fea2a1'),
    "128x128_occ3_t10_halfempty/c2": ('9a1ac4bf4032f0b9', '0eb4e3f30a779e7d', '5d8a6fe3e4fea2a1'),
    "128x128_occ3_t10_halfempty/c3": ('63679ba11795af27', '0eb4e3f30a779e7d', '5d8a6fe3e4fea2a1'),
    "128x128_occ3_t10_halfempty/c4": ('74e8b2aff2c081a5', '0eb4e3f30a779e7d', '5d8a6fe3e4fea2a1'),
    "128x128_occ3_t10_halfempty/c5": ('6579960aff7cf1e1', '0eb4e3f30a779e7d', '5d8a6fe3e4fea2a1'),
    "128x128_occ3_t10_halfempty/c6": ('bb1a329e6bd35f23', '0eb4e3f30a779e7d', '5d8a6fe3e4fea2a1'),
    "128x128_occ3_t10_halfempty/c7": ('3e66c6eedf68c27a', '0eb4e3f30a779e7d', '5d8a6fe3e4fea2a1'),
    "128x128_occ3_t10_halfempty/c8": ('74660af1955bd45c', '0eb4e3f30a779e7d', '5d8a6fe3e4fea2a1'),
    "128x128_occ3_t10_halfempty/c9": ('ab0acddb0bfef494', '0eb4e3f30a779e7d', '5d8a6fe3e4fea2a1'),
    "128x128_nokeys_t10/c0": ('6b66240ecad2f325', '05ab0e0f82b60fa7', 'dff8672c1fd6c9b9'),
    "128x128_nokeys_t10/c1": ('7c0d7d1c05ae49ff', '05ab0e0f82b60fa7', 'dff8672c1fd6c9b9'),
    "128x128_nokeys_t10/c2": ('83d7afd61818c4e0', '05ab0e0f82b60fa7', 'dff8672c1fd6c9b9'),
    "128x128_nokeys_t10/c3": ('d1181f9f6134bbec', '05ab0e0f82b60fa7', 'dff8672c1fd6c9b9'),
    "128x128_nokeys_t10/c4": ('28a32e2d5102577f', '05ab0e0f82b60fa7', 'dff8672c1fd6c9b9'),
    "128x128_nokeys_t10/c5": ('9b0dc4b15a24509a', '05ab0e0f82b60fa7', 'dff8672c1fd6c9b9'),
    "128x128_nokeys_t10/c6": ('eda1f95ec8ecf8d5', '05ab0e0f82b60fa7', 'dff8672c1fd6c9b9'),
    "128x128_nokeys_t10/c7": ('9b9db02aebe8cc60', '05ab0e0f82b60fa7', 'dff8672c1fd6c9b9'),
    "128x128_nokeys_t10/c8": ('0c4efd545095d2bd', '05ab0e0f82b60fa7', 'dff8672c1fd6c9b9'),
    "128x128_nokeys_t10/c9": ('ebbdb05d02210a47', '05ab0e0f82b60fa7', 'dff8672c1fd6c9b9'),
}


def make_scenes() -> dict:
    """The scenes of the fixture, from the env (how the fixture was made; the test reads the stored copy)."""
    from envs.uav_env import UAVTrackingEnv

    keys = [("uav", "position"), ("targets", "position"), ("targets", "size"), ("targets", "heading"),
            ("targets", "appearance"), ("scene", "seed"), ("occluders", "centre"), ("occluders", "height"),
            ("occluders", "radius")]
    scenes = {}
    for (w, h), occ, t in itertools.product([(128, 128), (640, 480)], [0, 3], [1, 10]):
        b, seed = (6 if w == 128 else 2), 100 + w + 7 * occ + t
        cfg = {"num_envs": b, "targets": {"num": t, "speed": [0.5, 1.5]}, "camera": {"width": w, "height": h}}
        if occ:
            cfg["occluders"] = dict(OCC, num=occ)
        env = UAVTrackingEnv(cfg, seed=seed)
        td, g, frames = env.reset(), torch.Generator().manual_seed(seed), []
        for step in range(61):
            if step % 20 == 0:
                frames.append(td)
            a = torch.zeros(b, 3) if step < 30 else torch.rand(b, 3, generator=g) * 2 - 1
            td = env.step(td.set("action", a))["next"]
        scene = {"width": w, "height": h, "R": env.mount_rotation.clone(), "K": env.intrinsics.clone()}
        scene.update({"/".join(k): torch.cat([f.get(k) for f in frames]) for k in keys if k in frames[0].keys(True)})
        scenes[f"{w}x{h}_occ{occ}_t{t}"] = scene
    half = dict(scenes["128x128_occ3_t10"])
    half["uav/position"] = half["uav/position"].clone()
    half["uav/position"][1::2, 0] += 500.0
    scenes["128x128_occ3_t10_halfempty"] = half
    scenes["128x128_nokeys_t10"] = {k: v for k, v in scenes["128x128_occ0_t10"].items() if not k.startswith("occluders/")}
    return scenes


def to_td(scene: dict) -> TensorDict:
    d: dict = {}
    for k, v in scene.items():
        if "/" in k:
            group, key = k.split("/")
            d.setdefault(group, {})[key] = v
    return TensorDict(d, batch_size=[scene["scene/seed"].shape[0]])


def digest(a: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()[:16]


def render(scene: dict, **kw):
    r = RenderTransform(Camera(width=scene["width"], height=scene["height"]), scene["R"], scene["K"], **kw)
    r.generator = torch.Generator().manual_seed(7)
    td = r.forward(to_td(scene))
    return (td["pixels"].permute(0, 2, 3, 1).contiguous().numpy(), td["truth", "instance_map"].contiguous().numpy(),
            td["truth", "visible"].contiguous().numpy())


@pytest.fixture(scope="module")
def scenes():
    return torch.load(SCENES, weights_only=True)


def test_digests_cover_every_scene_and_config(scenes):
    assert sorted(DIGESTS) == sorted(f"{s}/c{i}" for s in scenes for i in range(len(CONFIGS)))


@pytest.mark.parametrize("name", ["128x128_occ0_t1", "128x128_occ0_t10", "128x128_occ3_t1", "128x128_occ3_t10",
                                  "640x480_occ0_t1", "640x480_occ0_t10", "640x480_occ3_t1", "640x480_occ3_t10",
                                  "128x128_occ3_t10_halfempty", "128x128_nokeys_t10"])
def test_render_is_pixel_exact(scenes, name):
    bad = []
    for i, kw in enumerate(CONFIGS):
        got = tuple(digest(a) for a in render(scenes[name], **kw))
        want = DIGESTS[f"{name}/c{i}"]
        bad += [f"c{i} {kw} {what}" for what, g, w in zip(("pixels", "instance_map", "visible"), got, want) if g != w]
    assert not bad, f"{name}: output differs from the reference renderer: {bad}"


def test_split_batches_render_the_same(scenes):
    """Frames do not depend on their batch neighbours (noise aside, which draws one offset per frame)."""
    scene = scenes["128x128_occ3_t10"]
    whole = render(scene, noise_std=0.0)
    halves = [render({k: (v[s] if torch.is_tensor(v) and v.dim() and k not in ("R", "K") else v)
                      for k, v in scene.items()}, noise_std=0.0) for s in (slice(0, 10), slice(10, None))]
    for a, parts in zip(whole, zip(*halves)):
        assert np.array_equal(a, np.concatenate(parts))


@pytest.mark.parametrize("mode", ["histogram", "boxes"])
def test_each_way_of_counting_is_exact(scenes, monkeypatch, mode):
    """Force every frame through one way of counting visible pixels (the default picks per frame)."""
    cost = (1e9, 1e9, 0.0, 0.0, 0.0) if mode == "histogram" else (1.0, 1.0, 0.0, 1e9, 0.0)
    monkeypatch.setattr(render_mod, "_COST", cost)
    for name in ("128x128_occ3_t10", "640x480_occ3_t10", "128x128_occ3_t1", "128x128_occ3_t10_halfempty"):
        i = 3  # texture, noise, no stripes (the visible fractions do not depend on the appearance)
        assert digest(render(scenes[name], **CONFIGS[i])[2]) == DIGESTS[f"{name}/c{i}"][2], (name, mode)


def reference_geometry(r: RenderTransform, td: TensorDict):
    """The renderer's geometry as it was: batched torch on ``[..., 4, 2]`` polygons (OpenCV fixed point)."""
    def to_cv(uv):
        return ((uv - 0.5).clamp(-1e6, 1e6) * 16.0).round().to(torch.int32).numpy()

    cam_pos, pos = td["uav", "position"].float(), td["targets", "position"].float()
    size, heading = td["targets", "size"].float(), td["targets", "heading"].float()
    b, t = pos.shape[:2]
    R, K = r.world_R, r.world_K
    uv, z = project(footprint_corners(pos, size, heading).reshape(b, t * 4, 3), cam_pos, R, K)
    uv, z = uv.reshape(b, t, 4, 2), z.reshape(b, t, 4)
    front = (z > 0).all(-1)
    area = torch.where(front, polygon_area(uv), torch.zeros_like(uv[..., 0, 0]))
    lo, hi = uv.amin(-2), uv.amax(-2)
    draw = front & (hi[..., 0] > 0) & (lo[..., 0] < r.width) & (hi[..., 1] > 0) & (lo[..., 1] < r.height) & (area > 1e-6)
    uv = inset_polygon(uv, area)
    phase = td["targets", "appearance"][..., 3].float()
    frac = ((torch.arange(2) + phase.unsqueeze(-1)) / 2) % 1.0
    x_local = (0.1 + 0.8 * frac - 0.5) * size[..., :1]
    centre = pos.unsqueeze(-2) + torch.stack([torch.cos(heading), torch.sin(heading)], -1).unsqueeze(-2) * x_local.unsqueeze(-1)
    s_size = torch.stack([0.12 * size[..., 0], 0.9 * size[..., 1]], -1).unsqueeze(-2).expand(b, t, 2, 2)
    suv, _ = project(footprint_corners(centre, s_size, heading.unsqueeze(-1).expand(b, t, 2)).reshape(b, t * 8, 3), cam_pos, R, K)
    suv = suv.reshape(b, t, 2, 4, 2)
    stripes = to_cv(inset_polygon(suv, polygon_area(suv)))
    centre_d, height, radius = td["occluders", "centre"].float(), td["occluders", "height"].float(), td["occluders", "radius"].float()
    kd = radius.shape[1]
    ang = torch.arange(32) * (2 * torch.pi / 32)
    rim = centre_d.unsqueeze(-2) + radius[..., None, None] * torch.stack([torch.cos(ang), torch.sin(ang)], -1)
    rim = torch.cat([rim, height[..., None, None].expand(b, kd, 32, 1)], -1)
    duv, _ = project(rim.reshape(b, kd * 32, 3), cam_pos, R, K)
    return to_cv(uv), stripes, area, draw, to_cv(duv.reshape(b, kd, 32, 2))


def random_scene(seed: int):
    g = torch.Generator().manual_seed(seed)

    def u(*shape, lo=0.0, hi=1.0):
        return torch.rand(*shape, generator=g) * (hi - lo) + lo

    b, t, kd = int(u(1, lo=1, hi=300)), int(u(1, lo=1, hi=13)), int(u(1, lo=1, hi=5))
    cam = Camera(width=int(u(1, lo=16, hi=700)), height=int(u(1, lo=16, hi=500)), hfov_deg=float(u(1, lo=30, hi=150)),
                 pitch_deg=float(u(1, lo=-60, hi=60)), roll_deg=float(u(1, lo=-20, hi=20)), yaw_deg=float(u(1, hi=360)))
    scale = float(10 ** u(1, lo=-1, hi=2))  # targets from a few pixels to much larger than the image
    td = TensorDict({
        "uav": {"position": torch.cat([u(b, 2, lo=-5, hi=5), u(b, 1, lo=0.5, hi=40)], -1)},
        "targets": {"position": u(b, t, 2, lo=-10, hi=10) * scale, "size": u(b, t, 2, lo=1e-3, hi=6) * scale,
                    "heading": u(b, t, lo=-20, hi=20), "appearance": u(b, t, 4)},
        "scene": {"seed": torch.randint(0, 2**31, (b,), generator=g)},
        "occluders": {"centre": u(b, kd, 2, lo=-10, hi=10), "height": u(b, kd, hi=3), "radius": u(b, kd, lo=0.1, hi=2)},
    }, batch_size=[b])
    return cam, td


@pytest.mark.parametrize("seed", range(12))
def test_geometry_matches_the_torch_reference_bit_for_bit(seed):
    cam, td = random_scene(seed)
    r = RenderTransform(cam)
    corners, stripes, area, draw, (discs, *_) = r._geometry(td)
    ref = reference_geometry(r, td)
    assert np.array_equal(corners, ref[0]) and np.array_equal(stripes, ref[1]) and np.array_equal(discs, ref[4])
    assert torch.equal(area, ref[2]) and np.array_equal(draw, ref[3].numpy())
