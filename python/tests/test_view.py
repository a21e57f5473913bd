"""`speclink view` in a real browser (headless Chromium through selenium) and under bad requests:
the page draws the scene and the solutions of `speclink connect`, follows a drag of the start
point to the new solutions (compared with `speclink connect` at the new point), the server
answers hostile requests with 4xx and a message, keeps answering while slow solves run, listens
on 127.0.0.1 only and stops cleanly on SIGINT and SIGTERM.

Skips (saying why) only where Chromium cannot start. SPECLINK_VIEW_SCREENSHOT=FILE saves the
page after the drag (as the test does into its scratch folder) (docs/renders/view.png is made so)."""

import http.client
import json
import os
import re
import shutil
import signal
import subprocess
import threading
import time
import urllib.error
import urllib.request

import pytest

from conftest import CLI, DATA_DIR, run_cli

SCENE = DATA_DIR / "scenes" / "glass-sphere.json"
FROM = (0.2, 0.1, 0.0)  # under the glass ball: two refractions to the light
TIME_LIMIT = 4.0  # seconds per solve (--time-limit)


class View:
    """A `speclink view` process on a free port, its address read from its first line."""

    def __init__(self, *extra, scene=SCENE):
        self.proc = subprocess.Popen(
            [CLI, "view", "--scene", str(scene), "--port", "0", "--quiet", *map(str, extra)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline()
        match = re.search(r"on http://127\.0\.0\.1:(\d+)/", line)
        if not match:
            self.proc.kill()
            raise AssertionError(f"speclink view did not print its address: {line!r} "
                                 f"{self.proc.stderr.read()}")
        self.port = int(match.group(1))
        self.url = f"http://127.0.0.1:{self.port}/"

    def stop(self, sig=signal.SIGTERM):
        self.proc.send_signal(sig)
        out, err = self.proc.communicate(timeout=20)
        return self.proc.returncode, out, err


@pytest.fixture(scope="module")
def view():
    v = View("--from", ",".join(map(str, FROM)), "--time-limit", TIME_LIMIT)
    yield v
    code, out, err = v.stop(signal.SIGINT)  # Ctrl-C
    assert code == 0, err
    assert "speclink view: stopped" in out


def call(view, method, path, body=None, headers=None):
    """(status, parsed JSON answer) of one request."""
    conn = http.client.HTTPConnection("127.0.0.1", view.port, timeout=60)
    data = body if isinstance(body, (bytes, type(None))) else body.encode()
    conn.request(method, path, body=data,
                 headers=headers if headers is not None else {"Content-Type": "application/json"})
    r = conn.getresponse()
    text = r.read()
    conn.close()
    try:
        return r.status, json.loads(text)
    except ValueError:
        return r.status, text


def connect(point_from, point_to, bounces, seeds, scratch, solver="lm", scene=SCENE):
    """`speclink connect`'s solutions for the same points, as its JSON has them."""
    out = scratch / f"connect-{time.monotonic_ns()}.json"
    run_cli("connect", "--scene", scene, "--from", ",".join(map(repr, point_from)),
            "--to", ",".join(map(repr, point_to)), "--bounces", bounces, "--seeds", seeds,
            "--solver", solver, "--json", out, "--quiet")
    return json.loads(out.read_text())["solutions"]


def assert_same_solutions(shown, expected, scale):
    assert len(shown) == len(expected) > 0, (len(shown), len(expected))
    for s, e in zip(shown, expected):
        assert s["signature"] == e["signature"]
        assert len(s["vertices"]) == len(e["vertices"])
        for a, b in zip(s["vertices"], e["vertices"]):
            assert a["event"] == b["event"]
            for x, y in zip(a["position"], b["position"]):
                assert abs(x - y) <= 1e-12 * scale, (a, b)
        assert s["iterations"] == e["iterations"]
        assert abs(s["residual"] - e["residual"]) <= 1e-15 * scale


@pytest.fixture(scope="module")
def browser():
    from selenium import webdriver
    from selenium.common.exceptions import WebDriverException
    from selenium.webdriver.chrome.service import Service

    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    driver_path = shutil.which("chromedriver")
    if not chromium or not driver_path:
        pytest.skip("Chromium cannot start: chromium or chromedriver is not installed "
                    "(Debian: chromium chromium-driver; scripts/setup.sh installs them)")
    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1100,750",
              "--disable-dev-shm-usage"):
        options.add_argument(a)
    try:
        driver = webdriver.Chrome(service=Service(driver_path), options=options)
    except WebDriverException as e:
        pytest.skip(f"Chromium cannot start here: {e.msg}")
    yield driver
    driver.quit()


def wait_for(driver, script, timeout=60):
    from selenium.webdriver.support.ui import WebDriverWait
    WebDriverWait(driver, timeout, poll_frequency=0.1).until(lambda d: d.execute_script(script))


SETTLED = ("const v = window.speclinkView; return v && v.ready && !v.pending && v.solved && "
           "v.solveCount > %d && v.solved.from.every((x, i) => x === v.from[i]);")


def open_page(view, browser):
    """The server's scene, and the page's state once it has drawn it and solved (no error)."""
    status, scene = call(view, "GET", "/api/scene")
    assert status == 200
    browser.get(view.url)
    wait_for(browser, SETTLED % 0)
    state = browser.execute_script("return window.speclinkView;")
    assert state["error"] is None
    return scene, state


def test_page_draws_the_scene_and_follows_a_drag(view, browser, scratch):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    scene, state = open_page(view, browser)
    # The scene: every object drawn, analytic shapes and meshes as triangles.
    assert [(o["name"], o["kind"]) for o in state["objects"]] == [
        (o["name"], "points" if o["backend"] == "cloud" else "mesh") for o in scene["objects"]]
    assert all(o["count"] > 0 for o in state["objects"])
    scale = scene["scale"]
    # The known path: through the ball (refract in, refract out) to the light, as connect has it.
    assert state["from"] == list(FROM)
    assert state["to"] == scene["lights"][0]["centre"]
    bounces, seeds = scene["defaults"]["bounces"], scene["defaults"]["seeds"]
    before = state["solutions"]
    assert_same_solutions(before, connect(FROM, state["to"], bounces, seeds, scratch), scale)
    assert any(s["signature"] == "ball:refract-in -> ball:refract-out" for s in before)
    check_drawn(state)

    # Drag the start point 24 pixels to the left, in steps, as a user would (about 0.2 along -x,
    # within the ball's caustic on the floor).
    canvas = browser.find_element(By.ID, "view")
    at = browser.execute_script("return speclinkView.screenOf('from');")
    size = canvas.size
    count = state["solveCount"]
    chain = ActionChains(browser, duration=50)
    chain.move_to_element_with_offset(canvas, int(at["x"] - size["width"] / 2),
                                      int(at["y"] - size["height"] / 2))
    chain.click_and_hold()
    for _ in range(4):
        chain.move_by_offset(-6, 0)
    chain.release()
    chain.perform()
    wait_for(browser, SETTLED % count)
    after = browser.execute_script("return window.speclinkView;")
    assert after["error"] is None
    moved = after["from"]
    assert moved[0] < FROM[0] - 0.05  # it went left, level (on the floor)
    assert abs(moved[2] - FROM[2]) < 1e-9
    assert after["solveCount"] > count + 1  # solved while dragging, and at the end
    assert after["solved"]["from"] == moved
    expected = connect(moved, after["to"], bounces, seeds, scratch)
    assert_same_solutions(after["solutions"], expected, scale)
    assert after["solutions"][0]["vertices"][0]["position"] != before[0]["vertices"][0]["position"]
    check_drawn(after)
    # The panel lists each solution with its residual and iterations, and the failed seeds.
    panel = browser.find_element(By.ID, "solutions").text
    assert panel.count("residual") == len(after["solutions"])
    assert f"{after['stats']['failed']} failed" in browser.find_element(By.ID, "status").text
    shot = os.environ.get("SPECLINK_VIEW_SCREENSHOT")
    browser.save_screenshot(shot or str(scratch / "view.png"))

    # The thesis's descent from the form: many iterations each, drawn dimmed beside the paths.
    from selenium.webdriver.support.ui import Select
    Select(browser.find_element(By.ID, "solver")).select_by_visible_text("gd")
    count = after["solveCount"]
    browser.find_element(By.CSS_SELECTOR, "#controls button").click()
    wait_for(browser, SETTLED % count)
    gd = browser.execute_script("return window.speclinkView;")
    assert gd["error"] is None
    expected = connect(gd["solved"]["from"], gd["solved"]["to"], bounces, seeds, scratch, "gd")
    assert_same_solutions(gd["solutions"], expected, scale)
    assert all(s["iterations"] > 10 for s in gd["solutions"])
    check_drawn(gd)
    assert gd["iterateLines"] > 10 * len(gd["solutions"])


@pytest.mark.parametrize("name", ["glass-sphere-mesh.json", "glass-sphere-cloud.json"])
def test_meshes_and_clouds_are_drawn_with_their_solutions(name, browser, scratch):
    """The ball as a triangle mesh and as a raw point cloud (splats): drawn as triangles and as
    points, and the same solutions as `speclink connect` on them."""
    scene_file = DATA_DIR / "scenes" / name
    v = View("--from", ",".join(map(str, FROM)), scene=scene_file)
    try:
        scene, state = open_page(v, browser)
        ball = scene["objects"][0]
        assert ball["backend"] == ("mesh" if "mesh" in name else "cloud")
        drawn = state["objects"][0]
        if ball["backend"] == "cloud":
            assert drawn["kind"] == "points"
            assert drawn["count"] == ball["points_drawn"] == ball["point_count"] > 1000
        else:
            assert drawn["kind"] == "mesh"
            assert drawn["count"] == ball["triangles_drawn"] == ball["triangle_count"] > 100
        expected = connect(FROM, state["to"], scene["defaults"]["bounces"],
                           scene["defaults"]["seeds"], scratch, scene=scene_file)
        assert_same_solutions(state["solutions"], expected, scene["scale"])
        check_drawn(state)
    finally:
        code, _, err = v.stop()
    assert code == 0, err


def check_drawn(state):
    """Each solution is drawn as a line from the start through its vertices to the target
    (float32 in the line's buffer), with its iterates beside it."""
    assert len(state["paths"]) == len(state["solutions"])
    for drawn, s in zip(state["paths"], state["solutions"]):
        points = [state["solved"]["from"], *[v["position"] for v in s["vertices"]],
                  state["solved"]["to"]]
        assert len(drawn) == len(points)
        for p, q in zip(drawn, points):
            assert max(abs(a - b) for a, b in zip(p, q)) < 1e-5 * max(1.0, *map(abs, q))
    assert state["iterateLines"] == sum(len(s["iterates"]) for s in state["solutions"]) > 0


def test_bad_requests_are_answered_4xx_with_a_message(view):
    cases = [
        ("POST", "/api/solve", "not json", 400, "malformed JSON"),
        ("POST", "/api/solve", '{"from": [NaN, 0, 0]}', 400, "malformed JSON"),
        ("POST", "/api/solve", '{"from": [0, 0]}', 400, "from: expected [x, y, z]"),
        ("POST", "/api/solve", '{"to": [0, 0, 1e999]}', 400, "number overflow"),
        ("POST", "/api/solve", '{"bounces": 1000}', 400, "bounces: 1000 is not in [1, 8]"),
        ("POST", "/api/solve", '{"seeds": 100000000}', 400, "seeds: 100000000 is not in"),
        ("POST", "/api/solve", '{"solver": ["lm"]}', 400, "solver: expected"),
        ("POST", "/api/solve", '{"path": "../../etc/passwd"}', 400, "unknown key 'path'"),
        ("POST", "/api/solve", "[" * 20000 + "]" * 20000, 400, "nested deeper"),
        ("POST", "/api/solve", b"{" + b" " * (100 << 10) + b"}", 413, "too large"),
        ("GET", "/no/such/page", None, 404, "no such page"),
        ("GET", "/view.js/../../../etc/passwd", None, 404, "no such page"),
        ("GET", "/three/../../../../../etc/passwd", None, 404, "no such page"),
        ("GET", "/three/build/three.js", None, 404, "no such page"),
        ("POST", "/api/scene", "{}", 404, ""),
    ]
    for method, path, body, want, message in cases:
        status, answer = call(view, method, path, body)
        assert status == want, (method, path, status, answer)
        assert isinstance(answer, dict) and message in answer["error"], (path, answer)
    # A raw request line with a traversal, unnormalized by any client library.
    for target in ("/../../../../etc/passwd", "/%2e%2e/%2e%2e/etc/passwd", "//etc/passwd"):
        conn = http.client.HTTPConnection("127.0.0.1", view.port, timeout=30)
        conn.putrequest("GET", target, skip_host=True, skip_accept_encoding=True)
        conn.putheader("Host", f"127.0.0.1:{view.port}")
        conn.endheaders()
        r = conn.getresponse()
        text = r.read()
        conn.close()
        assert 400 <= r.status < 500, (target, r.status)
        assert b"root:" not in text
    # A form's or another site's post (no JSON content type), and another host name (a page
    # that rebinds its own name to 127.0.0.1).
    status, answer = call(view, "POST", "/api/solve", "{}", {"Content-Type": "text/plain"})
    assert status == 415 and "application/json" in answer["error"]
    # Media types are case-insensitive: this one is JSON (a bad key, so no solve runs).
    status, answer = call(view, "POST", "/api/solve", '{"form": 1}',
                          {"Content-Type": "Application/JSON; charset=UTF-8"})
    assert status == 400 and "unknown key 'form'" in answer["error"]
    status, answer = call(view, "GET", "/api/scene", None, {"Host": f"evil.example:{view.port}"})
    assert status == 403 and "unexpected Host 'evil.example" in answer["error"]
    assert call(view, "GET", "/api/scene", None, {"Host": f"localhost:{view.port}"})[0] == 200
    # Still answering.
    assert call(view, "GET", "/api/scene")[0] == 200
    assert call(view, "GET", "/")[0] == 200


def test_slow_solves_do_not_block_other_requests(view):
    heavy = json.dumps({"bounces": 8, "seeds": 1024, "solver": "gd"})
    answers = []

    def slow():
        t0 = time.monotonic()
        answers.append((call(view, "POST", "/api/solve", heavy), time.monotonic() - t0))

    threads = [threading.Thread(target=slow) for _ in range(2)]
    for t in threads:
        t.start()
    time.sleep(0.5)
    t0 = time.monotonic()
    status, scene = call(view, "GET", "/api/scene")
    scene_seconds = time.monotonic() - t0
    assert status == 200 and scene["objects"]
    # Both solve slots taken: a third solve is refused at once, not queued.
    status, busy = call(view, "POST", "/api/solve", heavy)
    assert all(t.is_alive() for t in threads), "the slow solves ended before the other requests"
    assert status == 429 and "busy" in busy["error"]
    assert scene_seconds < 2.0
    for t in threads:
        t.join()
    for (status, answer), seconds in answers:
        assert status == 200
        assert answer["stats"]["timed_out"] is True
        assert answer["stats"]["seeds"] < 8 * 1024
        # Stopped at the limit, give or take one solve (and the load of a shared machine).
        assert seconds < TIME_LIMIT + 10


def test_listens_on_127_0_0_1_only_and_stops_on_sigterm():
    v = View()
    try:
        listening = []
        for table in ("/proc/net/tcp", "/proc/net/tcp6"):
            if not os.path.exists(table):
                continue
            with open(table) as f:
                for row in f.read().splitlines()[1:]:
                    local, state = row.split()[1], row.split()[3]
                    address, port = local.split(":")
                    if int(port, 16) == v.port and state == "0A":  # LISTEN
                        listening.append(address)
        assert listening == ["0100007F"]  # 127.0.0.1, and nothing on IPv6
        urllib.request.urlopen(v.url, timeout=30).read()
    finally:
        code, out, err = v.stop(signal.SIGTERM)
    assert code == 0, err
    assert "speclink view: stopped" in out
    with pytest.raises(urllib.error.URLError):
        urllib.request.urlopen(v.url, timeout=5)


def test_bad_command_lines_say_what_is_wrong(scratch):
    for args, message in [
        (["view"], "--scene S.json is required"),
        (["view", "--scene", SCENE, "--port", "70000"], "--port"),
        (["view", "--scene", SCENE, "--time-limit", "0"], "--time-limit"),
        (["view", "--scene", SCENE, "--from", "1,2"], "--from"),
        (["view", "--scene", scratch / "missing.json"], "missing.json"),
    ]:
        r = run_cli(*args, check=False)
        assert r.returncode in (1, 2), (args, r.returncode)
        assert message in r.stderr, (args, r.stderr)
