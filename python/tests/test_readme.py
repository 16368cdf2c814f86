"""python/README.md's examples, run as doctests (the device example on the simulator)."""
import doctest
import os

from conftest import ROOT


def test_readme_examples(sim_port):
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        # The code fences end an example's expected output.
        text = "\n".join(
            "" if line.startswith("```") else line
            for line in (ROOT / "python" / "README.md").read_text().splitlines()
        )
        test = doctest.DocTestParser().get_doctest(text, {"port": sim_port}, "README.md", "README.md", 0)
        runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
        runner.run(test)
        r = runner.summarize()
    finally:
        os.chdir(cwd)
    assert r.attempted > 10 and r.failed == 0, r
