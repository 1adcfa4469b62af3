"""The README documents every topic, parameter and level, and shows the figures it promises."""
from pathlib import Path

from rollover_monitor import topics
from rollover_monitor.risk.levels import Level
from rollover_monitor.settings import PARAMS

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / 'README.md').read_text()


def test_every_parameter_is_documented():
    missing = [p.name for p in PARAMS if f'`{p.name}`' not in README]
    assert not missing


def test_every_topic_and_type_is_documented():
    for topic, msgtype in {**topics.INPUT_TOPICS, **topics.OUTPUT_TOPICS}.items():
        assert f'`{topic}`' in README, topic
        assert msgtype.replace('/msg/', '/') in README, msgtype


def test_every_level_is_documented():
    for level in Level:
        assert level.name in README


def test_images_shown_in_readme_exist():
    import re
    for path in re.findall(r'!\[[^\]]*\]\(([^)]+)\)', README):
        assert (ROOT / path).is_file(), path
