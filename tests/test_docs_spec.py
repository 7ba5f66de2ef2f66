"""Every rule and section of the specification that the code cites has its anchor on the
shipped specification page (docs/spec.md), so a `# SPEC R18b` in the source can be
looked up: the citations are collected from the .py files under src/ (single rules,
"R5-3D" names, lists such as "R1, R2, R6", ranges such as "R16-R18b" and "sections 1
and 6"), and each must have its MyST label `(spec-r18b)=` or `(spec-section-6)=`."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SPEC_PAGE = ROOT / "docs" / "spec.md"

RULE = r"R\d+[a-z]?(?:-3Db?)?"  # R5, R18b, R5-3D, R5-3Db
ITEM = rf"(?:{RULE}(?:-{RULE})?|sections?\s+\d+(?:-\d+)?(?:\s+and\s+\d+)?)"
CITATION = re.compile(rf"SPEC\s+({ITEM}(?:(?:,\s*|\s+and\s+|;\s*in 3D,\s*){ITEM})*)")
BARE_RULE = re.compile(rf"(?<![\w.-])({RULE}(?:-{RULE})?)(?![\w])")


def _expand_rules(text: str) -> set[str]:
    """R16-R18b -> R16, R17, R18, R18b; R5-3D stays one name."""
    if re.fullmatch(RULE, text):
        return {text}
    first, last = text.split("-R")
    last = "R" + last
    lo, hi = int(re.match(r"R(\d+)", first)[1]), int(re.match(r"R(\d+)", last)[1])
    assert lo <= hi, text
    return {first, last} | {f"R{k}" for k in range(lo, hi + 1)}


def anchors_of(citation: str) -> set[str]:
    """The anchors one `SPEC ...` citation (what follows "SPEC ") stands for."""
    out: set[str] = set()
    for section in re.finditer(r"sections?\s+(\d+)(?:-(\d+))?(?:\s+and\s+(\d+))?", citation):
        a, b, c = section.groups()
        numbers = set(range(int(a), int(b or a) + 1)) | ({int(c)} if c else set())
        out |= {f"spec-section-{k}" for k in numbers}
    rest = re.sub(r"sections?\s+\d+(?:-\d+)?(?:\s+and\s+\d+)?", " ", citation)
    for rule in re.finditer(rf"{RULE}(?:-{RULE})?", rest):
        out |= {f"spec-{r.lower()}" for r in _expand_rules(rule[0])}
    return out


def cited() -> dict[str, set[str]]:
    """anchor -> the files that cite it, over every .py file under src/."""
    found: dict[str, set[str]] = {}
    for path in sorted((ROOT / "src").rglob("*.py")):
        text = path.read_text(encoding="utf-8")
        where = str(path.relative_to(ROOT))
        for m in CITATION.finditer(text):
            for anchor in anchors_of(m[1]):
                found.setdefault(anchor, set()).add(where)
        for m in BARE_RULE.finditer(text):  # "(R12)" after a SPEC citation, and the like
            for anchor in anchors_of(m[1]):
                found.setdefault(anchor, set()).add(where)
    return found


def page_anchors() -> set[str]:
    return set(re.findall(r"^\s*(?:- )?\((spec-[a-z0-9-]+)\)=\s*$", SPEC_PAGE.read_text(), re.M))


CITED = cited()


def test_the_collector_reads_every_form_of_citation():
    assert anchors_of("R5") == {"spec-r5"}
    assert anchors_of("R5-3Db") == {"spec-r5-3db"}
    assert anchors_of("R16-R18b") == {"spec-r16", "spec-r17", "spec-r18", "spec-r18b"}
    assert anchors_of("R1, R2, R6, R7, R13") == {f"spec-r{k}" for k in (1, 2, 6, 7, 13)}
    assert anchors_of("sections 1 and 6") == {"spec-section-1", "spec-section-6"}
    assert anchors_of("sections 4-5, R20") == {"spec-section-4", "spec-section-5", "spec-r20"}
    assert CITATION.search("# SPEC section 4; in 3D, section 5")[1].endswith("section 5")
    assert BARE_RULE.findall("R_min, R2D2x, (R12), SPEC R4b.") == ["R12", "R4b"]


def test_the_code_cites_the_specification():
    # the collector is not vacuous: the rules the engine is built on are all cited
    for anchor in ("spec-r1", "spec-r5", "spec-r5-3d", "spec-r15", "spec-r18b",
                   "spec-section-6"):  # fmt: skip
        assert anchor in CITED, anchor


@pytest.mark.parametrize("anchor", sorted(CITED))
def test_every_cited_rule_has_its_anchor(anchor):
    assert anchor in page_anchors(), (
        f"{anchor} is cited in {sorted(CITED[anchor])} but docs/spec.md has no ({anchor})= label"
    )


def test_every_rule_and_section_of_the_page_has_an_anchor():
    text = SPEC_PAGE.read_text()
    anchors = page_anchors()
    sections = re.findall(r"^## (\d+)\. ", text, re.M)
    assert len(sections) >= 14
    for number in sections:
        assert f"spec-section-{number}" in anchors, number
    rules = re.findall(rf"^\s*(?:- )?({RULE})[ .(:]", text, re.M)
    assert len(rules) >= 29
    for rule in rules:
        assert f"spec-{rule.lower()}" in anchors, rule
    # and each label stands right before its rule or section
    for label, nxt in re.findall(r"^\s*(?:- )?\((spec-[a-z0-9-]+)\)=\s*\n\s*(.*)$", text, re.M):
        name = label.removeprefix("spec-")
        if name.startswith("section-"):
            assert nxt.startswith(f"## {name.removeprefix('section-')}. "), label
        else:
            assert nxt.lower().startswith(name), label


def test_no_document_points_outside_the_repository():
    docs = ROOT / "docs"
    texts = [ROOT / "README.md", *sorted(docs.rglob("*.md")), *sorted(docs.rglob("*.rst")),
             *sorted((ROOT / "examples").glob("*.py"))]  # fmt: skip
    for path in texts:
        if "_build" in path.parts or "auto_examples" in path.parts:
            continue
        text = path.read_text(encoding="utf-8")
        for target in re.findall(r"\]\(([^)#\s]+)", text):  # Markdown links
            if re.match(r"[a-z]+:", target):
                continue  # a URL, not a file
            where = (path.parent / target).resolve()
            assert where.is_relative_to(ROOT), (path, target)
        assert "paper.md" not in text and "SPEC.md" not in text, path
