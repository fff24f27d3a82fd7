"""The user documentation (`make docs`): the Sphinx site builds with warnings as errors and every
cross-reference resolved, has the start page and every page of its toctree, a page for every
module of the package, links only to its own files and to public URLs, and its start page renders
in headless Chromium. One build (about 40 s on 2 cores) serves every test here."""

import ipaddress
import pkgutil
import re
import shutil
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

import numpy as np
import pytest
from matplotlib.image import imread

import cdpr_reconfig_ros

REPO = Path(__file__).resolve().parents[2]
DOCS = REPO / "docs"
# the pages the start page must list (the content pages, the generated references, the contract)
PAGES = {
    "concepts", "simulation", "faults_and_recovery", "recording_and_review", "safety", "performance",
    "testing", "development", "decisions", "nodes", "contract", "api",
}  # fmt: skip

# The module's tests share one build: under `make test` (--dist loadgroup) they run on one worker.
pytestmark = pytest.mark.xdist_group("docs_site")


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """The site as `make docs` builds it, into a temporary directory."""
    out = tmp_path_factory.mktemp("docs")
    command = [sys.executable, "-m", "sphinx", "-E", "-j", "auto", "-b", "html", "-n", "-W", "--keep-going", "-q"]
    build = subprocess.run(
        [*command, str(DOCS), str(out / "html"), "-d", str(out / "doctrees")],
        capture_output=True, text=True, timeout=600, stdin=subprocess.DEVNULL,
    )  # fmt: skip
    assert build.returncode == 0, f"sphinx-build failed:\n{build.stderr[-6000:]}"
    return out / "html"


def read(page: Path) -> str:
    return page.read_text(encoding="utf-8") if page.is_file() else ""


def toctree_entries() -> list[str]:
    """The pages that the start page's toctrees list, in order."""
    blocks = re.findall(r"```\{toctree\}\n(.*?)```", (DOCS / "index.md").read_text(), re.S)
    return [line.strip() for block in blocks for line in block.splitlines() if line.strip() and line[0] != ":"]


class Links(HTMLParser):
    """Every address a page refers to: href and src of any element."""

    def __init__(self):
        super().__init__()
        self.addresses: list[str] = []

    def handle_starttag(self, tag, attrs):
        self.addresses += [value for name, value in attrs if name in ("href", "src") and value is not None]


def addresses(page: Path) -> list[str]:
    parser = Links()
    parser.feed(page.read_text(encoding="utf-8"))
    return parser.addresses


def is_public(host: str) -> bool:
    """A host name on the internet: not this machine, not a private network."""
    if not host or host == "localhost" or host.endswith((".local", ".localhost", ".internal")) or "." not in host:
        return False
    try:
        return ipaddress.ip_address(host).is_global
    except ValueError:  # a name, not an address
        return True


def outside(site: Path, page: Path, address: str) -> str | None:
    """Why the address leaves the site's own files and public URLs, or None."""
    parts = urlsplit(address)
    if parts.scheme in ("http", "https"):
        return None if is_public(parts.hostname or "") else "not a public URL"
    if parts.scheme == "javascript":  # Sphinx's search page: a script action, no address
        return None
    if parts.scheme or parts.netloc or address.startswith("/"):
        return "an absolute or non-web address"
    if not parts.path:  # #anchor on the same page
        return None
    target = (page.parent / unquote(parts.path)).resolve()
    if not target.is_relative_to(site.resolve()):
        return "a path outside the site"
    return None if target.exists() else "a missing file"


def test_the_start_page_lists_every_page_and_each_is_built(site):
    entries = toctree_entries()
    assert PAGES <= set(entries), f"not in the start page's toctree: {sorted(PAGES - set(entries))}"
    assert len(entries) == len(set(entries))
    start = (site / "index.html").read_text(encoding="utf-8")
    links = set(addresses(site / "index.html"))
    for entry in entries:
        assert (site / f"{entry}.html").is_file(), entry
        assert f"{entry}.html" in links, f"the start page does not link {entry}.html"
    assert "<img" in start and "cdpr_reconfig_ros" in start


def test_every_page_in_docs_is_in_the_site(site):
    sources = {p.stem for p in DOCS.glob("*.md")} - {"index"}
    assert sources <= set(toctree_entries()), f"pages in docs/ missing from the toctree: {sources}"
    assert all((site / f"{name}.html").is_file() for name in sources)


def test_every_module_of_the_package_has_its_api_page(site):
    walk = pkgutil.walk_packages(cdpr_reconfig_ros.__path__, "cdpr_reconfig_ros.")
    modules = ["cdpr_reconfig_ros", *(m.name for m in walk if not m.name.rpartition(".")[2].startswith("_"))]
    assert len(modules) > 50  # the subpackages were walked, not only the top level
    missing = [m for m in modules if f'id="module-{m}"' not in read(site / "_api" / f"{m}.html")]
    assert not missing, f"modules without an API page: {missing}"
    api = set(addresses(site / "api.html"))
    assert "_api/cdpr_reconfig_ros.html" in api  # the API page leads to the package's tree


def test_no_page_links_outside_the_site_except_public_urls(site):
    pages = sorted(site.rglob("*.html"))
    assert len(pages) > len(PAGES)
    bad = [
        f"{page.relative_to(site)}: {address} ({why})"
        for page in pages
        for address in addresses(page)
        if (why := outside(site, page, address))
    ]
    assert not bad, "\n".join(bad[:20])
    # no path of the machine that built it: neither the repository's nor the folder around it
    leaks = [p.relative_to(site) for p in pages if str(REPO.parent) + "/" in read(p)]
    assert not leaks, leaks


def test_the_link_check_tells_the_site_from_elsewhere(tmp_path):
    site = tmp_path / "html"
    site.mkdir()
    page = site / "index.html"
    page.write_text("<html></html>")
    (site / "concepts.html").write_text("<html></html>")
    assert outside(site, page, "concepts.html#the-criterion-cdpr-reconfig-check") is None
    assert outside(site, page, "https://docs.ros.org/en/jazzy/") is None
    assert outside(site, page, "#top") is None
    assert outside(site, page, "../README.md") == "a path outside the site"
    assert outside(site, page, "no_such_page.html") == "a missing file"
    assert outside(site, page, f"file://{REPO}/README.md") == "an absolute or non-web address"
    assert outside(site, page, str(REPO / "README.md")) == "an absolute or non-web address"
    assert outside(site, page, "http://localhost:8000/") == "not a public URL"
    assert outside(site, page, "http://192.168.1.10/docs") == "not a public URL"


LOAD_CHECK = """<script>window.addEventListener("load", () => {
  for (const img of document.images)
    img.setAttribute("data-loaded", img.complete && img.naturalWidth > 0 ? "yes" : "no");
  document.body.setAttribute("data-images", document.images.length);
});</script></body>"""


def headless(browser: str, profile: Path, *args) -> subprocess.CompletedProcess:
    return subprocess.run(
        [browser, "--headless", "--disable-gpu", "--no-sandbox", f"--user-data-dir={profile}",
         "--virtual-time-budget=10000", *args],
        capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL,
    )  # fmt: skip


def test_the_start_page_renders_in_chromium_with_its_figure(site, tmp_path):
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    if browser is None:
        pytest.skip("chromium not installed (apt-get install chromium); .ci/run installs it")
    probe = site / "probe.html"  # the start page plus a script marking each image, beside it
    probe.write_text(read(site / "index.html").replace("</body>", LOAD_CHECK), encoding="utf-8")
    try:
        dom = headless(browser, tmp_path / "profile", "--dump-dom", probe.as_uri())
    finally:
        probe.unlink()
    assert dom.returncode == 0, dom.stderr
    images = re.search(r'data-images="(\d+)"', dom.stdout)
    assert images and int(images.group(1)) >= 1, dom.stdout[-2000:]
    assert dom.stdout.count('data-loaded="yes"') == int(images.group(1)) and 'data-loaded="no"' not in dom.stdout

    shot = tmp_path / "start.png"
    run = headless(browser, tmp_path / "profile", "--hide-scrollbars", "--window-size=1280,1000",
                   f"--screenshot={shot}", (site / "index.html").as_uri())  # fmt: skip
    assert run.returncode == 0 and shot.is_file(), run.stderr
    assert shot.stat().st_size > 20_000
    pixels = imread(shot)[..., :3]
    assert pixels.shape[:2] == (1000, 1280)
    colours = np.unique((pixels * 255).astype(np.uint8).reshape(-1, 3), axis=0)
    assert len(colours) > 200  # text, the navigation, the figure: not a blank or unstyled page
    assert (pixels.min(axis=2) < 0.5).mean() > 0.01  # dark pixels (text) cover some of it
    assert (pixels.min(axis=2) > 0.9).mean() > 0.3  # on the theme's light background
