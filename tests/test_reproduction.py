"""REPRODUCTION.md is exactly what the stored results give (it cannot drift from them)."""

from hfic_drake import reproduction


def test_document_matches_the_stored_results():
    assert reproduction.main(["--check"]) == 0


def test_every_claim_holds_in_the_stored_results():
    text = reproduction.render()
    rows = [line for line in text.splitlines() if line.startswith("| ") and "holds" not in line]
    assert len(rows) == 6
    assert all("| yes |" in row for row in rows), [r for r in rows if "| yes |" not in r]
