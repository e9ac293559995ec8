"""A character from the workspace in a real browser: picked in the spec editor, its
symmetry and lock tables shown, its DoFs posed and its mesh drawn."""

from playwright.sync_api import expect

from conftest import png_pixels
from test_studio_characters import HULL_FACES, HULL_VERTICES, write_character, write_stl

SLOW = 60_000  # ms: a busy 2-core machine
FOLDER = "e2e_robots"


def red_pixels(png: bytes) -> int:
    """How many pixels of a screenshot are the hull's red (rgba 0.9 0.1 0.1, lit)."""
    w, h, ch, px = png_pixels(png)
    return sum(1 for o in range(0, w * h * ch, ch)
               if px[o] > 120 and px[o + 1] < 0.5 * px[o] and px[o + 2] < 0.5 * px[o])


def test_a_workspace_character_is_picked_posed_and_drawn(page, studio):
    write_character(studio.workspace / FOLDER, "flapper")
    write_stl(studio.workspace / FOLDER / "hull.stl", HULL_VERTICES, HULL_FACES)
    page.reload()  # the page lists the characters as it starts
    page.wait_for_selector("[data-testid=view-spec][data-ready='1']", timeout=SLOW)
    expect(page.get_by_test_id("sym-thighs-S")).to_have_count(1, timeout=SLOW)  # the walker's

    page.get_by_test_id("character-select").select_option(f"{FOLDER}/flapper.yaml")
    expect(page.get_by_test_id("sym-flaps-S")).to_have_count(1, timeout=SLOW)
    expect(page.get_by_test_id("sym-thighs-S")).to_have_count(0)
    expect(page.get_by_test_id("lock-left_flap-R")).to_have_count(1)
    expect(page.get_by_test_id("lock-pelvis-R")).to_have_count(0)
    spec = lambda: page.evaluate("() => window.animaStudio.store.spec")  # noqa: E731
    assert spec()["character"] == f"../{FOLDER}/flapper.yaml"  # from specs/new-spec.yaml
    page.get_by_test_id("spec-path").fill("boats/one.yaml")
    assert spec()["character"] == f"../../{FOLDER}/flapper.yaml"
    expect(page.get_by_test_id("character-select")).to_have_value(f"{FOLDER}/flapper.yaml")

    page.get_by_test_id("tab-pose").click()
    page.wait_for_selector("[data-testid=view-pose][data-ready='1']", timeout=SLOW)
    expect(page.get_by_test_id("pose-status")).to_have_text("flapper: 2 DoFs")
    expect(page.get_by_test_id("pose-slider-left_flap_pitch")).to_have_attribute("max", "45")
    box = page.get_by_test_id("pose-canvas")
    expect(box).to_have_attribute("data-posed", "1", timeout=SLOW)
    page.wait_for_timeout(300)
    assert red_pixels(box.screenshot()) > 50  # the hull, a mesh, is drawn
    assert not page.console_errors, page.console_errors
