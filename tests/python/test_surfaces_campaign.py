"""The bad-input campaign over the new surfaces (surfaces_campaign.py) against the binary under
test: no panic, no lost file, no silent result, no unclear refusal, and every case that must
succeed succeeds."""

import os

import surfaces_campaign


def test_the_surfaces_campaign_has_only_good_outcomes():
    classes = surfaces_campaign.campaign(os.environ["TALUS_BIN"])
    bad = {k: v for k, v in classes.items() if k != "good"}
    assert not bad, "\n".join(f"{k}: {line}" for k, v in bad.items() for line in v)
    assert len(classes["good"]) >= 150, len(classes["good"])
