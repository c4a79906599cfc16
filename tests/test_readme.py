"""The README's session.toml example is a valid session file with the values it shows."""
import re
from pathlib import Path

from gaittool.session import parse_session_toml

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_session_toml_example_parses(tmp_path):
    block = re.search(r"```toml\n(.*?)```", README.read_text(), re.S).group(1)
    path = tmp_path / "session.toml"
    path.write_text(block)
    cfg = parse_session_toml(path)
    assert cfg.subject.mass == 72.0 and cfg.subject.sex == "female"
    assert cfg.trials.walking == ("walk03.c3d", "walk04.c3d")
    assert cfg.labels == {"Pat:KNEE_L": "LLEK"} and cfg.segments == {"RTH1": "RFemur"}
    assert cfg.filter.cutoff_hz == 6.0 and cfg.options.hip_method == "harrington"
