"""The locks' fade (spec `lock_fade`) in the spec editor, in a real browser."""

import re

from playwright.sync_api import expect

SLOW = 60_000  # ms: a busy 2-core machine


def _state(page):
    return page.evaluate("() => JSON.parse(JSON.stringify(window.animaStudio.store.spec))")


def _wait_valid(page):
    expect(page.get_by_test_id("spec-status")).to_have_attribute("data-valid", "1", timeout=SLOW)
    expect(page.get_by_test_id("spec-status")).to_have_text(re.compile(r"^valid"), timeout=SLOW)


def test_the_fade_is_edited_beside_the_locks(page, studio):
    page.wait_for_selector("[data-testid=view-spec][data-ready='1']", timeout=SLOW)
    page.get_by_test_id("spec-preset-select").select_option("biped-balanced")
    page.get_by_test_id("spec-from-preset").click()
    _wait_valid(page)
    assert "lock_fade" not in _state(page)
    page.get_by_test_id("fade-on").check()
    _wait_valid(page)
    assert _state(page)["lock_fade"] == {"start": 1_000_000, "end": 3_000_000}
    # end before start: the server's rule, at the field
    page.get_by_test_id("fade-end").fill("500")
    err = page.locator('[data-testid=view-spec] .field-error[data-path="lock_fade.end"]')
    expect(err).to_contain_text("must be greater than start", timeout=SLOW)
    page.get_by_test_id("fade-end").fill("4000000")
    _wait_valid(page)
    # a performance trigger: the first reward term, half the span
    page.get_by_test_id("fade-when").check()
    _wait_valid(page)
    assert _state(page)["lock_fade"] == {"start": 1_000_000, "end": 4_000_000, "over": 1_500_000,
                                         "when": {"term": "HeadHeightRelFeet", "satisfied": 0.5}}
    page.get_by_test_id("fade-term").fill("CoMVelXErr")
    err = page.locator('[data-testid=view-spec] .field-error[data-path="lock_fade.when.term"]')
    expect(err).to_contain_text("did you mean 'CoMVelXError'", timeout=SLOW)
    page.get_by_test_id("fade-term").fill("CoMVelXError")
    _wait_valid(page)
    page.get_by_test_id("fade-on").uncheck()
    _wait_valid(page)
    assert "lock_fade" not in _state(page)
    assert not page.console_errors, page.console_errors
