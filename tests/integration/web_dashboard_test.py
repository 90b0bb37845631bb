"""The web dashboard in a real browser (Debian's headless Chromium through chromium-driver and selenium):
gaitopt-web serves a database a running server writes; the study page's trials table grows while a study
runs, without the page reloading; a trial's page shows its trace and its FFT; every plot loads. Screenshots
go to tests/integration/web_dashboard-output/ in the build folder. Also: the dashboard is read-only, a
non-loopback address needs a token, and a request without it is refused."""

import json
import os
import re
import subprocess
import time
import urllib.error
import urllib.request

from selenium import webdriver
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By

from harness import run, study_file

DIRECT = urllib.request.build_opener(urllib.request.ProxyHandler({}))  # loopback only, never a proxy


def fetch(url, method="GET", headers=None):
    request = urllib.request.Request(url, method=method, headers=headers or {})
    try:
        with DIRECT.open(request, timeout=10) as response:
            return response.status, dict(response.headers), response.read()
    except urllib.error.HTTPError as error:
        return error.code, dict(error.headers), error.read()


def start_web(cluster, label, listen="127.0.0.1:0", env=None):
    process = cluster._spawn(label, [cluster.binary("web/gaitopt-web"), "--db", cluster.db_path, "--listen", listen,
                                     "--poll-ms", "100"], env=env)
    found = []
    cluster.wait_for(lambda: found.extend(re.findall(r"http://[^ ]+:(\d+)/", cluster.log(label))) or found, 20,
                     f"{label} to listen")
    return process, int(found[0])


def browser():
    options = webdriver.ChromeOptions()
    options.binary_location = "/usr/bin/chromium"
    for flag in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu", "--window-size=1400,2000",
                 "--no-proxy-server"):
        options.add_argument(flag)
    return webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=options)


def text_of(driver, element_id):
    """The element's text now, read in one step (the page redraws itself while it is read)."""
    return driver.execute_script("const e = document.getElementById(arguments[0]); return e ? e.textContent : '';",
                                 element_id)


def count(driver, selector):
    return driver.execute_script("return document.querySelectorAll(arguments[0]).length;", selector)


def image_loaded(driver, element_id):
    return driver.execute_script(
        "const img = document.getElementById(arguments[0]); return !!img && img.complete && img.naturalWidth > 0;",
        element_id)


def main(cluster):
    output = os.path.join(cluster.bindir, "tests", "integration", "web_dashboard-output")
    os.makedirs(output, exist_ok=True)
    cluster.start_server()
    cluster.create_study(study_file("web-live", budget=10, duration_s=2.0))
    _, port = start_web(cluster, "web")
    base = f"http://127.0.0.1:{port}"

    # Read-only, and shut to other methods.
    status, headers, body = fetch(base + "/api/studies", method="POST")
    assert status == 405 and headers.get("Allow") == "GET, HEAD" and b"read-only" in body, (status, body)
    status, _, body = fetch(base + "/api/study?name=nosuch")
    assert status == 404 and b"no study named 'nosuch'" in body, (status, body)

    driver = browser()
    ok = False
    try:
        driver.get(base + "/study?name=web-live")
        cluster.wait_for(lambda: text_of(driver, "trials"), 20, "the study page to draw")
        loaded_at = driver.execute_script("return window.gaitoptLoadedAt")
        assert count(driver, "#trials tbody tr") == 0
        agent = cluster.start_sim("web-live", "sim-web", pace=2.0)  # 1 s per trial
        # The table grows while the page stays loaded: some completed trials show before all ten have run.
        seen = []
        def completed_rows():
            seen.append(count(driver, "#trials tbody tr[data-state=completed]"))
            return seen[-1]
        cluster.wait_for(lambda: completed_rows() >= 1, 60, "completed trials to appear in the open page")
        driver.save_screenshot(os.path.join(output, "study-running.png"))
        def complete():
            completed_rows()
            return "10/10 completed" in text_of(driver, "progress")
        cluster.wait_for(complete, 90, "the page to show the study complete")
        completed_rows()  # the table as the page drew it with the study complete
        assert agent.wait(timeout=30) == 0
        assert driver.execute_script("return window.gaitoptLoadedAt") == loaded_at, "the page reloaded"
        assert len(driver.execute_script("return performance.getEntriesByType('navigation')")) == 1
        assert any(0 < count < 10 for count in seen) and seen[-1] == 10, f"the table did not grow live: {seen}"
        shown = driver.execute_script("return [...document.querySelectorAll('#trials tbody tr')]"
                                      ".map((row) => Number(row.dataset.trialId));")
        stored = cluster.query("SELECT t.id FROM trials t JOIN studies s ON s.id = t.study_id WHERE s.name = ? "
                               "ORDER BY t.seq", ("web-live",))
        assert shown == [row[0] for row in stored], (shown, stored)
        for kind in ("history", "regret", "parallel"):
            cluster.wait_for(lambda: image_loaded(driver, "plot-" + kind), 20, f"the {kind} plot to load")
        driver.save_screenshot(os.path.join(output, "study-complete.png"))

        # A trial's page: its trace and its FFT. The study is complete, so the page no longer redraws.
        time.sleep(1.5)
        first = driver.find_element(By.CSS_SELECTOR, "#trials tbody tr a[data-trial-link]")
        trial_id = int(first.get_attribute("data-trial-link"))
        first.click()
        cluster.wait_for(lambda: driver.find_elements(By.ID, "plot-fft"), 20, "the trial page to draw")
        cluster.wait_for(lambda: image_loaded(driver, "plot-fft") and image_loaded(driver, "plot-trace"), 20,
                         "the trace and FFT plots to load")
        heading = driver.execute_script("return document.querySelector('h1').textContent")
        assert f"Trial {trial_id} of study web-live" in heading, heading
        driver.save_screenshot(os.path.join(output, "trial-fft.png"))
        status, headers, svg = fetch(driver.find_element(By.ID, "plot-fft").get_attribute("src"))
        assert status == 200 and headers["Content-Type"] == "image/svg+xml", status
        title = re.search(r"<title>([^<]*)</title>", svg.decode()).group(1)
        assert f"trial {trial_id}" in title and "web-live" in title, title
        # The overlay of a second trial's spectrum.
        driver.find_element(By.NAME, "compare").send_keys(str(trial_id + 1))
        driver.find_element(By.CSS_SELECTOR, "#compare button").click()
        cluster.wait_for(lambda: "compare=" in driver.current_url and image_loaded(driver, "plot-fft"), 20,
                         "the compared spectrum to load")
        driver.save_screenshot(os.path.join(output, "trial-fft-compare.png"))

        # The study list.
        driver.get(base + "/")
        cluster.wait_for(lambda: count(driver, "#studies tr[data-study='web-live']") == 1, 20, "the study list")
        listed = driver.execute_script("return document.querySelector(\"#studies tr[data-study='web-live']\").textContent")
        assert "10/10" in listed, listed
        driver.save_screenshot(os.path.join(output, "studies.png"))
        # Nothing the pages do is blocked by their own security policy, and no script failed.
        problems = [entry for entry in driver.get_log("browser")
                    if entry["level"] == "SEVERE" and "Failed to load resource" not in entry["message"]]
        assert problems == [], problems
        ok = True
    finally:
        if not ok:  # what the browser saw, for the failure report
            try:
                driver.save_screenshot(os.path.join(output, "failure.png"))
                print("page at failure:", driver.current_url, driver.find_element(By.TAG_NAME, "body").text[:3000])
                for entry in driver.get_log("browser"):
                    print("browser console:", entry)
            except Exception as error:  # noqa: BLE001 - diagnostics only
                print("no diagnostics:", error)
        driver.quit()

    # Bound beyond loopback it needs a token, and asks every request for it.
    refused = subprocess.run([cluster.binary("web/gaitopt-web"), "--db", cluster.db_path, "--listen", "0.0.0.0:0"],
                             capture_output=True, text=True, timeout=20, env=cluster.env)
    assert refused.returncode == 2 and "not a loopback address" in refused.stderr, refused.stderr
    token = "lab-dashboard-token-0123456789"
    env = dict(cluster.env, GAITOPT_WEB_TOKEN=token)
    _, secured_port = start_web(cluster, "web-token", listen="0.0.0.0:0", env=env)
    secured = f"http://127.0.0.1:{secured_port}"
    status, _, body = fetch(secured + "/api/studies")
    assert status == 401 and b"token" in body, (status, body)
    assert fetch(secured + "/api/studies?token=wrong-token-000000000")[0] == 401
    status, headers, body = fetch(secured + "/api/studies?token=" + token)
    assert status == 200 and "gaitopt_token=" in headers.get("Set-Cookie", ""), headers
    assert json.loads(body)["studies"][0]["name"] == "web-live"
    assert fetch(secured + "/api/studies", headers={"Authorization": "Bearer " + token})[0] == 200
    assert fetch(secured + "/api/studies", headers={"Cookie": "gaitopt_token=" + token})[0] == 200
    print(f"screenshots in {output}: {sorted(os.listdir(output))}")


if __name__ == "__main__":
    run(main)
