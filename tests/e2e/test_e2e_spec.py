"""The spec editor and the pose editor in a real browser against a real studio."""

import re
import subprocess
import sys

import yaml
from playwright.sync_api import expect

from anima import spec as spec_lib

from conftest import REPO, canvas_variance, screenshot_stats, spec_state, wait_spec_valid

SLOW = 60_000  # ms: a busy 2-core machine


def _field(page, path):
    return page.locator(f'[data-testid=view-spec] .input[data-path="{path}"]')


def _error(page, path):
    return page.locator(f'[data-testid=view-spec] .field-error[data-path="{path}"]')


def test_build_spec_inline_error_save(page, studio):
    page.wait_for_selector("[data-testid=view-spec][data-ready='1']", timeout=SLOW)
    page.get_by_test_id("spec-preset-select").select_option("velocity-run")
    page.get_by_test_id("spec-from-preset").click()
    wait_spec_valid(page)
    rewards = page.locator("[data-testid=view-spec] .item-row.reward")
    expect(rewards).to_have_count(2)
    # the auto term of the real-time scalar is listed, marked auto
    auto = page.get_by_test_id("reward-row-CoMVelXError")
    expect(auto).to_have_attribute("data-auto", "1")
    expect(auto.locator(".badge")).to_have_text("auto")

    # tol_min >= tol_max: the server's rule, shown at tol_max
    _field(page, "rewards[0].tol_min").fill("5")
    err = _error(page, "rewards[0].tol_max")
    expect(err).to_be_visible(timeout=SLOW)
    expect(err).to_contain_text("must be greater than tol_min")
    expect(page.get_by_test_id("spec-status")).to_contain_text("rewards[0].tol_max")
    expect(_field(page, "rewards[0].tol_max")).to_have_class(re.compile(r"\binvalid\b"))
    # fix it
    _field(page, "rewards[0].tol_min").fill("0.5")
    wait_spec_valid(page)
    expect(err).to_be_hidden()

    # an auto term's tolerance edits the item's error_reward
    _field(page, "realtime_info[0].error_reward.tol_max").fill("0.01")
    expect(_error(page, "realtime_info[0].error_reward.tol_max")).to_contain_text(
        "must be greater than tol_min", timeout=SLOW)
    _field(page, "realtime_info[0].error_reward.tol_max").fill("2.5")
    wait_spec_valid(page)
    # the item's hint and the auto term's values are the server's (its check report)
    expect(page.get_by_test_id("rt-row-0").locator(".hint")).to_have_text(
        "→ CoMVelXError: tol 0.04…2.5, priority 0.4")

    # a real-time position adds an auto term; removing it takes the term away
    page.get_by_test_id("rp-add").click()
    expect(page.get_by_test_id("reward-row-LeftHandError")).to_have_count(1)
    wait_spec_valid(page)
    for key, default in (("tol_min", "0.2"), ("tol_max", "2"), ("priority", "0.3")):  # the spec's
        expect(_field(page, f"realtime_positions[0].error_reward.{key}")).to_have_attribute(
            "placeholder", default)
    page.get_by_test_id("rp-remove-0").click()
    expect(page.get_by_test_id("reward-row-LeftHandError")).to_have_count(0)

    # symmetry: S and A exclusive per pair; a lock
    s, a = page.get_by_test_id("sym-thighs-S"), page.get_by_test_id("sym-thighs-A")
    s.check()
    a.check()
    expect(s).not_to_be_checked()
    expect(a).to_be_checked()
    page.get_by_test_id("sym-shins-A").check()
    page.get_by_test_id("lock-head-R").check()
    # a body allowed to touch the ground (termination.allowed_contacts)
    expect(page.get_by_test_id("contact-left_foot")).to_be_checked()  # the walker's ground_ok
    page.get_by_test_id("contact-left_hand").check()
    wait_spec_valid(page)
    assert "left_hand" in spec_state(page)["termination"]["allowed_contacts"]
    assert spec_state(page)["symmetry"] == {"thighs": "A", "shins": "A"}
    assert spec_state(page)["locks"] == {"head": ["rotation"]}

    # save it
    page.get_by_test_id("spec-path").fill("e2e/velocity-edited.yaml")
    page.get_by_test_id("spec-save").click()
    expect(page.get_by_test_id("spec-save-status")).to_contain_text("saved specs/e2e/velocity-edited.yaml",
                                                                    timeout=SLOW)
    path = studio.workspace / "specs" / "e2e" / "velocity-edited.yaml"
    text = path.read_text()
    # anima check accepts the file
    r = subprocess.run([sys.executable, "-m", "anima.cli", "check", str(path)], cwd=REPO,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    loaded = spec_lib.load(path)
    assert text == spec_lib.dump(loaded)  # exactly what the server writes
    # ... and equals the editor's content
    assert spec_lib.to_dict(loaded) == spec_state(page)
    assert page.get_by_test_id("spec-yaml").text_content() == text
    data = yaml.safe_load(text)
    assert data["rewards"][0]["tol_min"] == 0.5
    assert data["realtime_info"][0]["error_reward"]["tol_max"] == 2.5
    assert data["symmetry"] == {"thighs": "A", "shins": "A"}
    assert data["locks"] == {"head": ["rotation"]}
    assert "left_hand" in data["termination"]["allowed_contacts"]

    # reopen it from the list
    page.get_by_test_id("spec-new").click()
    expect(page.get_by_test_id("spec-status")).to_contain_text("nothing to learn", timeout=SLOW)
    page.get_by_test_id("spec-open-select").select_option("e2e/velocity-edited.yaml")
    page.get_by_test_id("spec-open").click()
    expect(page.get_by_test_id("spec-path")).to_have_value("e2e/velocity-edited.yaml", timeout=SLOW)
    expect(page.get_by_test_id("sym-thighs-A")).to_be_checked()
    assert spec_state(page) == spec_lib.to_dict(loaded)
    assert not page.console_errors, page.console_errors


def test_errors_at_fields_of_other_sections(page):
    page.wait_for_selector("[data-testid=view-spec][data-ready='1']", timeout=SLOW)
    wait_spec_valid(page)
    # a priority out of range, then physics.ctrl_dt not a multiple of sim_dt
    _field(page, "rewards[0].priority").fill("1.5")
    expect(_error(page, "rewards[0].priority")).to_contain_text("must be in [0, 1]", timeout=SLOW)
    _field(page, "rewards[0].priority").fill("0.2")
    wait_spec_valid(page)
    _field(page, "physics.ctrl_dt").fill("0.012")
    expect(_error(page, "physics.ctrl_dt")).to_contain_text("whole multiple of sim_dt", timeout=SLOW)
    _field(page, "physics.ctrl_dt").fill("")
    wait_spec_valid(page)
    # nothing to learn: the error belongs to the rewards section
    page.get_by_test_id("reward-remove-0").click()
    expect(_error(page, "rewards")).to_contain_text("nothing to learn", timeout=SLOW)


def test_pose_editor_draws_saves_and_sets_initial_pose(page, studio, tmp_path):
    page.get_by_test_id("tab-pose").click()
    page.wait_for_selector("[data-testid=view-pose][data-ready='1']", timeout=SLOW)
    box = page.get_by_test_id("pose-canvas")
    expect(box).to_have_attribute("data-posed", "1", timeout=SLOW)
    canvas = "[data-testid=pose-canvas] canvas"
    page.wait_for_timeout(300)
    assert canvas_variance(page, canvas) > 50  # a blank canvas gives 0
    shot = box.screenshot()
    (tmp_path / "pose.png").write_bytes(shot)
    variance, colours = screenshot_stats(shot)
    assert variance > 50 and colours > 20, (variance, colours)
    before = page.evaluate(f"() => document.querySelector('{canvas}').toDataURL()")

    # a slider moves the arm: the body poses come back and the picture changes
    page.get_by_test_id("pose-value-left_upper_arm_flex").fill("90")
    page.get_by_test_id("pose-value-left_upper_arm_flex").dispatch_event("change")
    expect(box).to_have_attribute("data-posed", "2", timeout=SLOW)
    page.wait_for_timeout(300)
    after = page.evaluate(f"() => document.querySelector('{canvas}').toDataURL()")
    assert after != before
    expect(page.get_by_test_id("pose-slider-left_upper_arm_flex")).to_have_value("90")

    # save it, then use it as the spec's initial pose
    page.get_by_test_id("pose-name").fill("e2e_reach")
    page.get_by_test_id("pose-save").click()
    expect(page.get_by_test_id("pose-status")).to_contain_text("saved pose e2e_reach", timeout=SLOW)
    saved = yaml.safe_load((studio.workspace / "poses" / "e2e_reach.yaml").read_text())
    assert saved["left_upper_arm_flex"] == 90
    page.get_by_test_id("pose-use-initial").click()
    state = page.evaluate("() => window.animaStudio.store.spec")
    assert state["initial_pose"] == "e2e_reach" and state["poses"] == "../poses/_library.yaml"
    page.get_by_test_id("tab-spec").click()
    wait_spec_valid(page)
    expect(page.locator('[data-testid=view-spec] .input[data-path="initial_pose"]')).to_have_value(
        "saved:e2e_reach")
    assert not page.console_errors, page.console_errors


def test_every_preset_loads_valid_and_saves_back_equal(page, studio):
    """Each bundled preset opens in the editor as its YAML form, checks valid, and saving
    it unchanged writes a file that loads back to the same spec (scenes with options,
    positions, horizontal targets, symmetry, locks, poses...)."""
    page.wait_for_selector("[data-testid=view-spec][data-ready='1']", timeout=SLOW)
    _, presets = studio.api("GET", "/api/presets")
    assert len(presets) >= 5
    # the variants (-balanced, -antisymmetric) differ from their base only in numbers
    presets = [p for p in presets if not p["name"].endswith(("-balanced", "-antisymmetric"))]
    for p in presets:
        name = p["name"]
        _, preset = studio.api("GET", f"/api/presets/{name}")
        page.get_by_test_id("spec-preset-select").select_option(name)
        page.get_by_test_id("spec-from-preset").click()
        expect(page.get_by_test_id("spec-path")).to_have_value(re.compile(rf"^{re.escape(name)}"))
        wait_spec_valid(page)
        assert spec_state(page) == preset["spec"], name
        page.get_by_test_id("spec-path").fill(f"presets-copy/{name}.yaml")
        page.get_by_test_id("spec-save").click()
        expect(page.get_by_test_id("spec-save-status")).to_have_text(
            f"saved specs/presets-copy/{name}.yaml", timeout=SLOW)
        saved = spec_lib.load(studio.workspace / "specs" / "presets-copy" / f"{name}.yaml")
        assert saved == spec_lib.load(REPO / "presets" / f"{name}.yaml"), name
    assert not page.console_errors, page.console_errors


def test_perturbations_section_edits_pushes_and_randomization(page):
    """The Perturbations part: a push switched on with a force range (a wrong range's
    error at its field), a pushed body, a randomized mass; then switched off again."""
    page.wait_for_selector("[data-testid=view-spec][data-ready='1']", timeout=SLOW)
    wait_spec_valid(page)
    page.get_by_test_id("push-on").check()
    wait_spec_valid(page)
    assert spec_state(page)["perturbations"] == {"push": {"force": [100, 400]}}
    _field(page, "perturbations.push.force[0]").fill("500")
    err = _error(page, "perturbations.push.force[1]")
    expect(err).to_contain_text("must be >= min", timeout=SLOW)
    _field(page, "perturbations.push.force[0]").fill("200")
    wait_spec_valid(page)
    _field(page, "perturbations.push.duration[1]").fill("0.2")
    _field(page, "perturbations.push.duration[0]").fill("0.1")
    page.get_by_test_id("push-body-chest").check()
    _field(page, "perturbations.randomize.mass[0]").fill("0.9")
    _field(page, "perturbations.randomize.mass[1]").fill("1.1")
    wait_spec_valid(page)
    assert spec_state(page)["perturbations"] == {
        "push": {"force": [200, 400], "duration": [0.1, 0.2], "bodies": ["chest"]},
        "randomize": {"mass": [0.9, 1.1]}}
    page.get_by_test_id("push-on").uncheck()
    _field(page, "perturbations.randomize.mass[0]").fill("")
    _field(page, "perturbations.randomize.mass[1]").fill("")
    wait_spec_valid(page)
    assert "perturbations" not in spec_state(page)
    assert not page.console_errors, page.console_errors


def test_mirror_option_edits_augment_and_loss(page):
    """Mirror symmetry under the limb pairs: switched on (augmentation by default), a
    negative loss weight's error at its field, a weight; then switched off again."""
    page.wait_for_selector("[data-testid=view-spec][data-ready='1']", timeout=SLOW)
    wait_spec_valid(page)
    page.get_by_test_id("mirror-on").check()
    wait_spec_valid(page)
    assert spec_state(page)["mirror"] is True
    expect(page.get_by_test_id("mirror-augment")).to_be_checked()
    _field(page, "mirror.loss").fill("-1")
    expect(_error(page, "mirror.loss")).to_contain_text(">= 0", timeout=SLOW)
    _field(page, "mirror.loss").fill("0.5")
    page.get_by_test_id("mirror-augment").uncheck()
    wait_spec_valid(page)
    assert spec_state(page)["mirror"] == {"augment": False, "loss": 0.5}
    page.get_by_test_id("mirror-on").uncheck()
    wait_spec_valid(page)
    assert "mirror" not in spec_state(page)
    assert not page.console_errors, page.console_errors
