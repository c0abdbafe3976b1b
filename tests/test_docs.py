import pathlib
import re

DOCS = pathlib.Path(__file__).resolve().parents[1] / "docs"


def test_tutorial_runs(capsys):
    text = (DOCS / "tutorial.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) >= 5
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, "docs/tutorial.md", "exec"), namespace)
    assert namespace["res"].certified
