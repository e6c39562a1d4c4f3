"""A Meshcat server on a free local port answers HTTP with its page (no browser needed)."""

import urllib.request

from hfic_drake.systems import visualization as vis

# Direct connections only: a proxy from the environment (http_proxy) must not see 127.0.0.1.
_OPENER = urllib.request.build_opener(urllib.request.ProxyHandler({}))


def _get(url: str) -> tuple[int, str, bytes]:
    with _OPENER.open(url, timeout=10) as response:
        return response.status, response.headers.get("Content-Type", ""), response.read()


def test_meshcat_serves_its_page_on_a_local_port():
    meshcat = vis.start_meshcat(port=0, host="127.0.0.1")
    url = meshcat.web_url()
    assert url.startswith("http://127.0.0.1:")
    assert meshcat.port() > 0 and url.endswith(f":{meshcat.port()}")
    status, content_type, body = _get(url)
    assert status == 200
    assert "html" in content_type
    assert b"<html" in body.lower() and b"meshcat" in body.lower()


def test_cli_meshcat_serves_until_interrupted(tmp_path):
    """`hfic run --meshcat` prints the URL, keeps serving after the run, and stops on Ctrl-C."""
    import re
    import signal
    import subprocess
    import sys
    import time

    from hfic_drake.scenario.resources import diagrams_dir

    process = subprocess.Popen(
        [sys.executable, "-m", "hfic_drake.cli", "run", str(diagrams_dir() / "approach_flat.yaml"),
         "--duration", "0.05", "--out", str(tmp_path), "--meshcat", "--meshcat-port", "0"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        url, serving, deadline = None, False, time.time() + 120
        while time.time() < deadline and not serving:
            line = process.stdout.readline()
            if not line:
                break
            match = re.search(r"(http://\S+:\d+)", line)
            if match and url is None:
                url = match.group(1)
            serving = "keeps serving" in line
        assert url is not None and serving, "no Meshcat URL or serving message printed"
        status, _, body = _get(url)
        assert status == 200 and b"meshcat" in body.lower()
        process.send_signal(signal.SIGINT)
        assert process.wait(timeout=30) == 0
    finally:
        if process.poll() is None:
            process.kill()
