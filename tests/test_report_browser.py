"""``report.html`` in a real browser: headless Chromium (Debian's ``chromium`` and ``chromium-driver``) driven by
Selenium opens the report of a real run and of a real sweep, and checks that every image loads and every video
(a real evaluation's VP8 WebM, ``eval.video=1``) decodes and plays; the same checker reports a broken image and a missing video."""
from __future__ import annotations

import json
import os
import time
from pathlib import Path
from urllib.parse import unquote

import cv2
import numpy as np
import pytest
from selenium import webdriver
from selenium.webdriver.chrome.service import Service

from tests.test_train import run_app
from tracking_rl.viz.video import video_info

CHROMIUM = Path("/usr/bin/chromium")
CHROMEDRIVER = Path("/usr/bin/chromedriver")
EVAL = ["eval.episodes=2", "env.max_steps=30"]
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def browser():
    missing = [str(p) for p in (CHROMIUM, CHROMEDRIVER) if not p.is_file()]
    if missing:
        why = (f"needs Debian's chromium and chromium-driver (apt-get install chromium chromium-driver): "
               f"no {', '.join(missing)}")
        if os.environ.get("TRACKING_RL_REQUIRE_BROWSER"):
            pytest.fail(f"{why}, and TRACKING_RL_REQUIRE_BROWSER is set")
        pytest.skip(why)
    opts = webdriver.ChromeOptions()
    opts.binary_location = str(CHROMIUM)
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--autoplay-policy=no-user-gesture-required",
                "--window-size=1280,1600"):
        opts.add_argument(arg)
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("SE_OFFLINE", "true")  # the driver's path is given: Selenium Manager must never fetch one
        driver = webdriver.Chrome(service=Service(executable_path=str(CHROMEDRIVER)), options=opts)
        try:
            yield driver
        finally:
            driver.quit()


def page_media(driver, page: Path, timeout: float = 10.0) -> dict:
    """Open ``page``; ``{"images": [(src, loaded)], "videos": [(src, videoWidth)], "links": [url], "external":
    n}`` once every video has its metadata or has given up (``loaded``: ``complete`` and ``naturalWidth > 0``; width
    0: no video). ``links``: every ``src`` and ``href`` as the browser resolved it; ``external``: scripts and
    stylesheet links."""
    driver.get(page.resolve().as_uri())  # returns after the load event: the images have loaded or failed
    settled = ("return Array.from(document.querySelectorAll('video'))"
               ".every(v => v.readyState >= 1 || v.error || v.networkState === 3)")  # metadata, or no source
    deadline = time.monotonic() + timeout
    while not driver.execute_script(settled) and time.monotonic() < deadline:
        time.sleep(0.1)
    return driver.execute_script("""return {
        images: Array.from(document.images).map(i => [i.getAttribute('src'), i.complete && i.naturalWidth > 0]),
        videos: Array.from(document.querySelectorAll('video'))
            .map(v => [v.querySelector('source').getAttribute('src'), v.videoWidth]),
        links: Array.from(document.querySelectorAll('[src], [href]')).map(e => e.src || e.href),
        external: document.querySelectorAll('script, link').length};""")


def video_plays(driver, index: int, timeout: float = 10.0) -> float:
    """``play()`` the page's ``index``-th video; how far its ``currentTime`` then advanced (polled until 0.3 s or
    ``timeout``)."""
    failed = driver.execute_async_script("""const done = arguments[arguments.length - 1];
        const v = document.querySelectorAll('video')[arguments[0]];
        v.play().then(() => done(null), e => done(String(e)));""", index)
    assert failed is None, f"video {index}: play() was refused: {failed}"
    now = f"return document.querySelectorAll('video')[{index}].currentTime"
    start, deadline = driver.execute_script(now), time.monotonic() + timeout
    while driver.execute_script(now) - start < 0.3 and time.monotonic() < deadline:
        time.sleep(0.1)
    return driver.execute_script(now) - start


def evaluate_with_video(run: Path, policy: str, width: int, height: int) -> Path:
    """A real evaluation with its first episode as a video (``eval.video=1``: VP8 WebM, ``tracking_rl.viz``), at
    ``width x height`` (``env.camera.*``)."""
    run_app("tracking_rl.evaluate", f"policy={policy}", *EVAL, "eval.video=1", f"env.camera.width={width}",
            f"env.camera.height={height}", f"hydra.run.dir={run}")
    return run / "videos" / "episode_000.webm"


def report(directory: Path, log: Path, *overrides: str) -> Path:
    proc = run_app("tracking_rl.report", f"report.dir={directory}", *overrides, f"hydra.run.dir={log}")
    assert "warning" not in (proc.stdout + proc.stderr).lower(), proc.stdout + proc.stderr
    return directory / "report.html"


def assert_local(media: dict, directory: Path):
    """Everything the page links to is a file in ``directory`` (relative links, no network), and it loads no script
    or stylesheet."""
    prefix = directory.resolve().as_uri() + "/"
    assert media["external"] == 0
    assert media["links"] and all(u.startswith(prefix) for u in media["links"]), media["links"]
    assert all((directory / unquote(u[len(prefix):])).is_file() for u in media["links"]), media["links"]


def test_a_run_report_shows_its_plots_and_plays_its_video(browser, tmp_path):
    run = tmp_path / "run"
    evaluate_with_video(run, "pid", 160, 120)
    page = report(run, tmp_path / "report_log")

    media = page_media(browser, page)
    assert sorted(media["images"]) == [["errors.png", True], ["report.png", True], ["report_errors.png", True]]
    assert media["videos"] == [["videos/episode_000.webm", 160]]
    assert video_plays(browser, 0) >= 0.3
    assert_local(media, run)
    text = browser.find_element("tag name", "pre").text
    assert "policy: pid" in text and text.strip() == (run / ".hydra" / "config.yaml").read_text().strip()
    cells = browser.execute_script("return Array.from(document.querySelectorAll('table tr')).slice(1)"
                                   ".map(r => [r.cells[0].textContent, Number(r.cells[1].textContent)])")
    assert dict(cells) == pytest.approx(json.loads((run / "eval.json").read_text()), rel=1e-3)  # 4 digits shown

    shot = tmp_path / "screenshot.png"
    assert browser.save_screenshot(str(shot))
    assert shot.read_bytes()[:8] == PNG and shot.stat().st_size > 10_000


def test_a_sweep_report_has_a_row_plots_and_a_playing_video_per_group(browser, tmp_path):
    root = tmp_path / "sweep"
    widths = {"pid": 160, "ibvs": 128}
    for i, (policy, width) in enumerate(widths.items()):
        evaluate_with_video(root / f"{i}_{policy}", policy, width, width * 3 // 4)
    page = report(root, tmp_path / "report_log", "report.group_by=[policy]")

    media = page_media(browser, page)
    rows = browser.execute_script("return Array.from(document.querySelectorAll('table tr')).slice(1)"
                                  ".map(r => Array.from(r.cells).map(c => c.textContent))")
    assert [r[:2] for r in rows] == [["ibvs", "1"], ["pid", "1"]]
    markdown = (root / "report.md").read_text().splitlines()[2:]  # the same rows as report.md, cell for cell
    assert rows == [[c.strip() for c in line.strip("|").split("|")] for line in markdown]
    assert sorted(media["images"]) == [["0_pid/errors.png", True], ["1_ibvs/errors.png", True], ["report.png", True],
                                       ["report_errors.png", True]]
    assert sorted(media["videos"]) == [["0_pid/videos/episode_000.webm", 160], ["1_ibvs/videos/episode_000.webm", 128]]
    assert [video_plays(browser, i) >= 0.3 for i in range(2)] == [True, True]
    assert_local(media, root)


def test_the_checker_reports_a_broken_image_and_a_missing_video(browser, tmp_path):
    cv2.imwrite(str(tmp_path / "ok.png"), np.full((20, 30, 3), 128, np.uint8))
    page = tmp_path / "broken.html"
    page.write_text('<!DOCTYPE html><html><body><img src="ok.png"><img src="missing.png">'
                    '<video muted preload="auto"><source src="missing.webm" type="video/webm"></video></body></html>')
    media = page_media(browser, page)
    assert media["images"] == [["ok.png", True], ["missing.png", False]]
    assert media["videos"] == [["missing.webm", 0]]


@pytest.mark.parametrize("app, args, width", [
    ("tracking_rl.evaluate", ["policy=ibvs", "task=occlusion", "scene=occluders", "eval.episodes=2",
                              "env.max_steps=30"], 640),
    ("tracking_rl.mot_evaluate", ["tracker=bytetrack", "scene.mot.frames=12", "eval.episodes=2"], None),
])
def test_the_occlusion_and_mot_videos_play(browser, tmp_path, app, args, width):
    """The other tasks' videos (the occlusion task's overlays; MOT's in videos/<tracker>/) play in the report."""
    run = tmp_path / "run"
    run_app(app, *args, "eval.video=2", f"hydra.run.dir={run}")
    videos = sorted(str(p.relative_to(run)) for p in (run / "videos").rglob("*.webm"))
    assert len(videos) == 2
    page = report(run, tmp_path / "report_log")
    media = page_media(browser, page)
    assert [v[0] for v in media["videos"]] == videos
    assert [v[1] for v in media["videos"]] == [width or video_info(run / v)["width"] for v in videos]
    assert [video_plays(browser, i) >= 0.3 for i in range(2)] == [True, True]
    assert_local(media, run)
