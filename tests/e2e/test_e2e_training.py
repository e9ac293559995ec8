"""Training from the page: start a tiny run, watch curve points arrive, resume it."""

import time

from playwright.sync_api import expect

# A tiny learner (as tests/test_studio.py's): 8 characters x 8 steps per iteration, arms only.
TINY = {
    "character": "walker",
    "realtime_positions": [{"label": "LeftHand", "min": [0.1, 0.1, 0.9], "max": [0.5, 0.5, 1.5],
                            "generation": "random_at_episode_start"}],
    "locks": {"pelvis": ["rotation", "translation"], "spine": ["rotation", "translation"]},
    "termination": {"head_below": None, "ground_contact": False, "max_seconds": 2.0},
    "training": {"preset": "fast", "envs": 8, "unroll": 8, "batch_size": 32, "hidden": [16, 16],
                 "epochs": 1},
}
TRAIN_TIMEOUT = 240_000  # ms: jax compiles on a busy 2-core machine


def _points(page, key):
    el = page.locator(f'[data-testid="chart-{key}"]')
    return int(el.get_attribute("data-points") or 0) if el.count() else 0


def test_start_training_and_see_points(page, studio):
    status, _ = studio.api("PUT", "/api/specs/e2e-tiny.yaml", TINY)
    assert status in (200, 201)
    page.get_by_test_id("tab-training").click()
    source = page.get_by_test_id("train-source")
    expect(source.locator('option[value="spec:e2e-tiny.yaml"]')).to_have_count(1, timeout=30_000)
    source.select_option("spec:e2e-tiny.yaml")
    # a run is named after its spec unless the user names it
    expect(page.get_by_test_id("train-name")).to_have_attribute("placeholder", "e2e-tiny")
    page.get_by_test_id("train-name").fill("e2e-tiny")
    page.get_by_test_id("train-steps").fill("4096")
    page.get_by_test_id("train-start").click()
    expect(page.get_by_test_id("train-status")).to_contain_text("started e2e-tiny", timeout=30_000)
    expect(page.get_by_test_id("run-row-e2e-tiny")).to_be_visible(timeout=30_000)
    assert _points(page, "Policy/Entropy") == 0

    # the trainer reports at its end (4096 steps): one point on every curve
    entropy = page.locator('[data-testid="chart-Policy/Entropy"]')
    expect(entropy).to_have_attribute("data-points", "1", timeout=TRAIN_TIMEOUT)
    for key in ("Environment/Cumulative Reward", "Environment/Episode Length", "Policy/Learning Rate",
                "Rewards/LeftHandError", "Rewards/LeftHandError/satisfied", "Tracking/LeftHand"):
        expect(page.locator(f'[data-testid="chart-{key}"]')).to_have_attribute("data-points", "1")
    row = page.get_by_test_id("run-row-e2e-tiny")
    expect(row).to_have_attribute("data-status", "stopped", timeout=TRAIN_TIMEOUT)
    expect(row).to_contain_text("4,096")
    expect(row.locator("td").nth(1)).to_have_text("finished", timeout=30_000)  # not "stopped (0)"
    # the next run of that spec would be e2e-tiny-2
    page.get_by_test_id("train-name").fill("")
    expect(page.get_by_test_id("train-name")).to_have_attribute("placeholder", "e2e-tiny-2")

    # resume it a little further from the page: more points arrive on the same curves
    page.get_by_test_id("train-steps").fill(str(4096 + 64))
    resume = page.get_by_test_id("run-resume-e2e-tiny")
    expect(resume).to_be_enabled(timeout=30_000)
    resume.click()
    expect(page.get_by_test_id("train-status")).to_contain_text("resumed e2e-tiny", timeout=30_000)
    expect(entropy).to_have_attribute("data-points", "2", timeout=TRAIN_TIMEOUT)
    deadline = time.monotonic() + 120
    while studio.api("GET", "/api/runs/e2e-tiny")[1]["status"] == "running" and time.monotonic() < deadline:
        time.sleep(0.5)
    assert not page.console_errors, page.console_errors
