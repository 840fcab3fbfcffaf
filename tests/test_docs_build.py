"""The rendered documentation builds without a warning: the Markdown pages, the API reference
and the example gallery, whose ``plot_*`` examples are executed (docs/conf.py)."""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import nohands

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def html(tmp_path_factory, data_path) -> Path:
    """``sphinx-build -W -b html docs <tmp>`` (warnings are errors)."""
    out = tmp_path_factory.mktemp("docs") / "html"
    env = {**os.environ, "MPLBACKEND": "Agg"}
    done = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b",
                           "html", "-d", str(out.parent / "doctrees"), str(ROOT / "docs"),
                           str(out)], capture_output=True, text=True, env=env, timeout=900,
                          check=False)
    assert done.returncode == 0, f"sphinx-build failed:\n{done.stdout}\n{done.stderr}"
    return out


def test_pages_are_rendered(html):
    for page in ("index", "guide", "models", "profiles", "tasks", "cli", "api"):
        assert (html / f"{page}.html").is_file(), page
    assert "nohands solve" in (html / "cli.html").read_text()


def test_api_reference_documents_the_public_api(html):
    text = (html / "api.html").read_text()
    documented = set(re.findall(r'<dt class="sig sig-object py" id="([^"]+)"', text))
    assert {f"nohands.{name}" for name in nohands.__all__} <= documented
    assert "nohands.spec.run_spec" in documented
    assert "nohands.components.register_joint" in documented
    assert any(name.startswith("nohands.ocp.objective.") for name in documented)


def test_gallery_executes_the_fast_examples(html):
    gallery = html / "auto_examples"
    examples = sorted(p.stem for p in (ROOT / "examples").glob("*.py"))
    for name in examples:
        assert (gallery / f"{name}.html").is_file(), name
    for name in (n for n in examples if n.startswith("plot_")):
        figure = html / "_images" / f"sphx_glr_{name}_001.png"
        assert figure.stat().st_size > 10_000, name
        assert figure.name in (gallery / f"{name}.html").read_text()
    page = (gallery / "plot_benchmark_eigenvalues.html").read_text()
    assert "weave 4.292 m/s, capsize 6.024 m/s" in page          # the example's output
    assert "sphx-glr-script-out" not in (gallery / "lane_switch_fig_3_1.html").read_text()
