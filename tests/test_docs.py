"""The documentation: every relative link resolves, and the examples print what they say.

The README's quickstart is run by tests/test_engine.py, the Lagrangian example of
docs/guide/symbolic.md by tests/test_symbolic.py, the exact-flights example of
docs/guide/fast-paths.md by tests/test_exact.py; the periodic-orbit example of
docs/guide/maps-and-orbits.md is run here.
"""

import pathlib
import re
import unicodedata

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).parents[1]
PAGES = sorted([ROOT / "README.md", *(ROOT / "docs").rglob("*.md")])

# [text](target) and ![alt](target); a target has no spaces (a title after it is not used here)
LINK = re.compile(r"!?\[(?:[^\]\[]|\[[^\]]*\])*\]\(([^)\s]+)\)")
FENCE = re.compile(r"^```.*?^```", re.S | re.M)


def _slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"`", "", heading.strip().lower())
    kept = "".join(c for c in text
                   if c in " -_" or unicodedata.category(c)[0] in "LN")
    return kept.replace(" ", "-")


def _anchors(page: pathlib.Path) -> set[str]:
    text = FENCE.sub("", page.read_text(encoding="utf-8"))
    seen: dict[str, int] = {}
    out = set()
    for heading in re.findall(r"^#{1,6} +(.+?) *#*$", text, re.M):
        slug = _slug(heading)
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        out.add(slug if n == 0 else f"{slug}-{n}")
    return out


def _links(page: pathlib.Path) -> list[str]:
    text = FENCE.sub("", page.read_text(encoding="utf-8"))
    text = re.sub(r"`[^`\n]*`", "", text)  # inline code is not a link
    return LINK.findall(text)


def test_the_pages_are_found():
    names = {p.relative_to(ROOT).as_posix() for p in PAGES}
    assert {"README.md", "docs/index.md", "docs/README.md", "docs/benchmarks.md",
            "docs/developer.md", "docs/guide/simulate.md"} <= names


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_relative_link_resolves(page):
    broken = []
    for target in _links(page):
        if re.match(r"[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto:
            continue
        path, _, anchor = target.partition("#")
        dest = (page.parent / path).resolve() if path else page
        if not dest.exists():
            broken.append(f"{target}: no file {dest.relative_to(ROOT)}")
        elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
            broken.append(f"{target}: no heading #{anchor} in {dest.relative_to(ROOT)}")
    assert not broken, f"{page.relative_to(ROOT)}: " + "; ".join(broken)


def test_the_link_check_can_fail(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("# A heading\n\n[ok](page.md#a-heading) [gone](nowhere.md) "
                    "[no anchor](page.md#another) `[code](not-a-link.md)`\n"
                    "```\n[fenced](not-a-link-either.md)\n```\n", encoding="utf-8")
    assert _links(page) == ["page.md#a-heading", "nowhere.md", "page.md#another"]
    assert _anchors(page) == {"a-heading"}
    assert _slug("Rigid bodies on a floor (`systems.rigid_body`)") == \
        "rigid-bodies-on-a-floor-systemsrigid_body"
    assert _slug("Trajectories and `.npz` files") == "trajectories-and-npz-files"


def test_the_guide_index_lists_every_guide_page():
    index = (ROOT / "docs" / "index.md").read_text(encoding="utf-8")
    listed = set(re.findall(r"\(guide/([\w-]+\.md)\)", index))
    assert listed == {p.name for p in (ROOT / "docs" / "guide").glob("*.md")}


def test_the_readme_is_a_front_door():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(readme.splitlines()) <= 200
    assert "make test" in readme and "make figures" in readme


def test_the_periodic_orbit_example_prints_what_it_says(capsys):
    page = ROOT / "docs" / "guide" / "maps-and-orbits.md"
    code = next(c for c in re.findall(r"```python\n(.*?)```", page.read_text(encoding="utf-8"),
                                      re.S)
                if "continue_orbit(" in c)
    scope: dict = {}
    exec(compile(code, str(page), "exec"), scope)
    printed = capsys.readouterr().out
    assert "PERIOD_DOUBLING, parameter=1.5268237" in printed
    (bif,) = scope["branch"].bifurcations
    r = 0.5  # the closed form of docs/vibrating-table.md
    gamma_pd = np.hypot(np.pi * (1 - r) / (1 + r), 2 * (1 + r**2) / (1 + r) ** 2)
    assert bif.parameter == pytest.approx(gamma_pd, abs=1e-8)
