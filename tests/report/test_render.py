"""The report as viewers draw it: every page of the sample's report and of a real session's report rendered
by PDFium (Chrome, Edge) and MuPDF, with ink on every page and in every plot panel; the file read,
copied and merged by pypdf in strict mode, and parsed by MuPDF without syntax warnings."""
from __future__ import annotations

import io
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

pdfium = pytest.importorskip("pypdfium2")
pymupdf = pytest.importorskip("pymupdf")
from pypdf import PdfReader, PdfWriter  # noqa: E402

from gaittool.pipeline import report_session  # noqa: E402
from gaittool.report.collect import collect_results  # noqa: E402
from gaittool.report.pdf import PAGE_H, write_report  # noqa: E402

SAMPLE = Path(__file__).resolve().parents[2] / "sample_data" / "overground"
DPI = 72.0
#: A pixel is ink when its darkest channel is below this (white paper is 255; the lightest drawn colour, the
#: 18 % SD band, has a darkest channel of about 209).
INK_LEVEL = 230
#: Panels are checked inside their axes shrunk by this much (pt), so that spines and ticks do not count as ink.
INSET_PT = 4.0
MIN_PAGE_INK = 0.005
MIN_PANEL_INK = 0.003  # a panel holding only its message ("not tracked") has about 0.01


def _pdfium_pages(path: Path) -> list[np.ndarray]:
    doc = pdfium.PdfDocument(str(path))
    try:
        return [np.asarray(doc[i].render(scale=DPI / 72.0).to_pil().convert("RGB")).min(axis=2) for i in range(len(doc))]
    finally:
        doc.close()


def _mupdf_pages(path: Path) -> list[np.ndarray]:
    with pymupdf.open(str(path)) as doc:
        out = []
        for page in doc:
            pix = page.get_pixmap(dpi=int(DPI))
            rgb = np.frombuffer(pix.samples, np.uint8).reshape(pix.h, pix.w, pix.n)
            out.append(rgb[..., :3].min(axis=2))
        return out


def _ink(img: np.ndarray, rect=None) -> float:
    """Fraction of ink pixels of a page image (darkest channel per pixel), or of a rectangle
    (x0, y0, x1, y1) pt from the lower left."""
    if rect is not None:
        s = DPI / 72.0
        x0, y0, x1, y1 = rect
        img = img[int((PAGE_H - y1 + INSET_PT) * s):int((PAGE_H - y0 - INSET_PT) * s),
                  int((x0 + INSET_PT) * s):int((x1 - INSET_PT) * s)]
    return float((img < INK_LEVEL).mean()) if img.size else 0.0


def _check_rendering(pdf: Path, layout: list | None) -> None:
    """Ink on every page and in every panel, in both engines, and the two engines agree."""
    pymupdf.TOOLS.mupdf_warnings()  # clear
    engines = {"PDFium": _pdfium_pages(pdf), "MuPDF": _mupdf_pages(pdf)}
    warnings = pymupdf.TOOLS.mupdf_warnings()
    assert warnings == "", f"MuPDF: {warnings[:500]}"
    n = len(PdfReader(pdf).pages)
    for name, pages in engines.items():
        assert len(pages) == n
        for i, img in enumerate(pages):
            assert _ink(img) > MIN_PAGE_INK, f"{name} draws page {i + 1} of {pdf.name} (almost) blank"
    for page, title, rect in layout or ():
        ink = {name: _ink(pages[page], rect) for name, pages in engines.items()}
        for name, value in ink.items():
            assert value > MIN_PANEL_INK, f"{name}: panel '{title}' on page {page + 1} holds no ink ({value:.4f})"
        a, b = ink.values()
        assert min(a, b) > 0.5 * max(a, b), f"panel '{title}' on page {page + 1}: PDFium {a:.3f}, MuPDF {b:.3f} ink"


def _check_pypdf_strict(pdf: Path) -> None:
    reader = PdfReader(pdf, strict=True)
    copy = PdfWriter()
    for page in reader.pages:
        copy.add_page(page)
    copy.pages[0].merge_page(reader.pages[-1])
    buf = io.BytesIO()
    copy.write(buf)
    again = PdfReader(io.BytesIO(buf.getvalue()), strict=True)
    assert len(again.pages) == len(reader.pages)
    assert "Clinical gait analysis report" in again.pages[1].extract_text()


def _report(session: Path, tmp: Path, toml: str | None = None):
    """The CLI's report of a session (whole pipeline), and the same report from its results with the
    layout of its panels."""
    pdf = report_session(session)
    layout: list = []
    again = write_report(collect_results(session), out_pdf=tmp / "again.pdf", layout=layout)
    return pdf, again, layout


@pytest.fixture(scope="module")
def sample(tmp_path_factory):
    if not SAMPLE.is_dir():
        pytest.skip("sample_data/overground is absent")
    tmp = tmp_path_factory.mktemp("sample")
    session = tmp / "overground"
    shutil.copytree(SAMPLE, session, ignore=shutil.ignore_patterns("gaittool"))
    return _report(session, tmp)


@pytest.fixture(scope="module")
def fukuchi(tmp_path_factory, shared_data):
    d = shared_data / "fukuchi-wbds"
    if not (d / "WBDS01walkT01.c3d").is_file():
        pytest.skip("Fukuchi data absent")
    tmp = tmp_path_factory.mktemp("fukuchi")
    session = tmp / "WBDS01"
    session.mkdir()
    (session / "static.c3d").symlink_to(d / "WBDS01static1.c3d")
    (session / "walkT01.c3d").symlink_to(d / "WBDS01walkT01.c3d")
    (session / "session.toml").write_text('[subject]\nsex = "male"\nmass = 74.3\nheight = 1.725\n'
                                          '[options]\nmuscles = false\n')
    return _report(session, tmp)


@pytest.mark.parametrize("which", ["sample", "fukuchi"])
def test_every_page_and_panel_has_ink_in_pdfium_and_mupdf(which, request):
    pdf, again, layout = request.getfixturevalue(which)
    titles = [t for _, t, _ in layout]
    # the layout holds the clinical template's panels: 13 kinematic, 9 kinetic, 3 ground reaction, 12 muscle
    # curve panels, the MAP, the events timeline and the marker residuals
    assert len(layout) == 13 + 9 + 3 + 12 + 3, titles
    _check_rendering(pdf, None)
    _check_rendering(again, layout)


@pytest.mark.parametrize("which", ["sample", "fukuchi"])
def test_pypdf_strict_read_copy_merge(which, request):
    pdf, _, _ = request.getfixturevalue(which)
    _check_pypdf_strict(pdf)


def test_poppler_draws_the_same_ink(sample, tmp_path):
    if shutil.which("pdftoppm") is None:
        pytest.skip("poppler's pdftoppm is not installed")
    from PIL import Image

    pdf, again, layout = sample
    subprocess.run(["pdftoppm", "-r", str(int(DPI)), "-png", str(again), str(tmp_path / "p")], check=True)
    files = sorted(tmp_path.glob("p-*.png"), key=lambda f: int(f.stem.split("-")[-1]))
    pages = [np.asarray(Image.open(f).convert("RGB")).min(axis=2) for f in files]
    ref = _pdfium_pages(again)
    assert len(pages) == len(ref)
    for page, title, rect in layout:
        a, b = _ink(pages[page], rect), _ink(ref[page], rect)
        assert b > MIN_PANEL_INK and min(a, b) > 0.5 * max(a, b), f"'{title}': poppler {a:.3f}, PDFium {b:.3f}"


def test_default_report_has_normative_bands_gps_and_grf(sample):
    pdf, _, _ = sample
    text = "\n".join(p.extract_text() for p in PdfReader(pdf).pages)
    assert "Schwartz 2008, typically developing children, free speed" in text
    assert "CC BY-SA 4.0" in text
    assert "Gait Profile Score" in text and "GPS overall" in text
    assert "Ground reactions" in text and "Vertical ground reaction" in text
    assert "normal \u00b1 1 SD (Schwartz 2008" in text


def test_real_session_text(fukuchi):
    pdf, _, _ = fukuchi
    pages = [p.extract_text() for p in PdfReader(pdf).pages]
    assert "IORlower_ISB" not in "".join(pages)        # a marker-set name, not the patient
    assert "Height 1.73 m" in pages[0] or "1.73 m" in pages[0]
    kinematics = next(p for p in pages if p.startswith("Kinematics"))
    assert kinematics.count("not tracked") == 3       # trunk tilt, lean and rotation: no trunk markers


def test_stability_table_prints_the_sidecar_values_in_mm(sample):
    """The optional stability section: each trial's margins and toe clearance, mm to 0.1 (one trial's
    mean appears for its pooled side when the sample's two walks agree to the printed precision)."""
    from gaittool.report.content import pooled_parameters

    pdf, _, _ = sample
    text = PdfReader(pdf).pages[1].extract_text()
    assert "Stability and foot clearance" in text
    session = pdf.parent.parent
    pooled = pooled_parameters(collect_results(session))
    for name, label in (("mos_ml_hs", "Margin of stability ML"), ("min_toe_clearance", "Min. toe clearance")):
        m, s, n = pooled[name]["L"]
        assert f"{label} mm {m * 1000:.1f} \u00b1 {s * 1000:.1f} ({n})" in text
        assert 0 < m < 0.2
