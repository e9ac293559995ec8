"""The locks' fade (spec `lock_fade`) in the spec editor, in a real browser."""

from playwright.sync_api import expect

from conftest import spec_state, wait_spec_valid

SLOW = 60_000  # ms: a busy 2-core machine


def test_the_fade_is_edited_beside_the_locks(page, studio):
    page.wait_for_selector("[data-testid=view-spec][data-ready='1']", timeout=SLOW)
    page.get_by_test_id("spec-preset-select").select_option("biped-balanced")
    page.get_by_test_id("spec-from-preset").click()
    wait_spec_valid(page)
    assert "lock_fade" not in spec_state(page)
    page.get_by_test_id("fade-on").check()
    wait_spec_valid(page)
    assert spec_state(page)["lock_fade"] == {"start": 1_000_000, "end": 3_000_000}
    # end before start: the server's rule, at the field
    page.get_by_test_id("fade-end").fill("500")
    err = page.locator('[data-testid=view-spec] .field-error[data-path="lock_fade.end"]')
    expect(err).to_contain_text("must be greater than start", timeout=SLOW)
    page.get_by_test_id("fade-end").fill("4000000")
    wait_spec_valid(page)
    # a performance trigger: the first reward term, half the span
    page.get_by_test_id("fade-when").check()
    wait_spec_valid(page)
    assert spec_state(page)["lock_fade"] == {"start": 1_000_000, "end": 4_000_000, "over": 1_500_000,
                                         "when": {"term": "HeadHeightRelFeet", "satisfied": 0.5}}
    page.get_by_test_id("fade-term").fill("CoMVelXErr")
    err = page.locator('[data-testid=view-spec] .field-error[data-path="lock_fade.when.term"]')
    expect(err).to_contain_text("did you mean 'CoMVelXError'", timeout=SLOW)
    page.get_by_test_id("fade-term").fill("CoMVelXError")
    wait_spec_valid(page)
    page.get_by_test_id("fade-on").uncheck()
    wait_spec_valid(page)
    assert "lock_fade" not in spec_state(page)
    assert not page.console_errors, page.console_errors
