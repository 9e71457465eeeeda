#!/usr/bin/python3
"""The coordinator's dashboard in a real browser (issue 17): Debian's
chromium in headless mode, driven over the DevTools protocol (a websocket
client written on the standard library below), against a real coordinator
and worker on 127.0.0.1.

    [RELIEF_DASHBOARD_SCREENSHOTS=DIR] dashboard_e2e.py --bin build/bin --source . \
        --work DIR --case dashboard

The page writes what it shows into <body data-*> attributes; the test reads
them with Runtime.evaluate and checks: a wrong token is refused (login box
again), the right one lists the running job, the job page's preview image
appears and grows, the worker list shows the worker, cancel works, and the
token is in sessionStorage only (not in the URL, not in a cookie). Waits are
bounded only so that a hang fails; no timing thresholds. Without chromium
the test is skipped (exit 77)."""

import base64
import json
import os
import shutil
import socket
import struct
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import farm_e2e as fe  # noqa: E402
from farm_e2e import Cluster, Fail, check, http  # noqa: E402

SKIP = 77
TOKEN = "dashboard-client-token"


# ------------------------------------------------------------ a websocket

class WebSocket:
    """RFC 6455, client side, text frames only: what the DevTools protocol
    needs."""

    def __init__(self, url, timeout=60):
        assert url.startswith("ws://")
        hostport, _, path = url[5:].partition("/")
        host, _, port = hostport.partition(":")
        self.sock = socket.create_connection((host, int(port)), timeout=timeout)
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall(("GET /%s HTTP/1.1\r\nHost: %s\r\nUpgrade: websocket\r\n"
                           "Connection: Upgrade\r\nSec-WebSocket-Key: %s\r\n"
                           "Sec-WebSocket-Version: 13\r\n\r\n" % (path, hostport, key)).encode())
        head = b""
        while b"\r\n\r\n" not in head:
            chunk = self.sock.recv(4096)
            if not chunk:
                raise Fail("the DevTools websocket closed during the handshake")
            head += chunk
        head, _, self.buf = head.partition(b"\r\n\r\n")
        if b" 101 " not in head.split(b"\r\n")[0]:
            raise Fail("DevTools websocket handshake refused: %r" % head[:200])

    def _read(self, n):
        while len(self.buf) < n:
            chunk = self.sock.recv(65536)
            if not chunk:
                raise Fail("the DevTools websocket closed")
            self.buf += chunk
        out, self.buf = self.buf[:n], self.buf[n:]
        return out

    def send(self, text):
        data = text.encode()
        head = bytearray([0x81])
        n = len(data)
        if n < 126:
            head.append(0x80 | n)
        elif n < 65536:
            head.append(0x80 | 126)
            head += struct.pack(">H", n)
        else:
            head.append(0x80 | 127)
            head += struct.pack(">Q", n)
        mask = os.urandom(4)
        head += mask
        self.sock.sendall(bytes(head) + bytes(b ^ mask[i % 4] for i, b in enumerate(data)))

    def recv(self):
        message = b""
        while True:
            b0, b1 = self._read(2)
            op, n = b0 & 0x0F, b1 & 0x7F
            if n == 126:
                n = struct.unpack(">H", self._read(2))[0]
            elif n == 127:
                n = struct.unpack(">Q", self._read(8))[0]
            mask = self._read(4) if b1 & 0x80 else None
            data = self._read(n)
            if mask:
                data = bytes(b ^ mask[i % 4] for i, b in enumerate(data))
            if op == 0x8:
                raise Fail("the DevTools websocket was closed by the browser")
            if op == 0x9:  # ping: answer, keep reading
                continue
            message += data
            if b0 & 0x80 and op in (0x0, 0x1, 0x2):
                return message.decode()


class DevTools:
    """One page's DevTools session: send(method, params) returns the result."""

    def __init__(self, ws_url):
        self.ws = WebSocket(ws_url)
        self.next_id = 0

    def send(self, method, **params):
        self.next_id += 1
        mid = self.next_id
        self.ws.send(json.dumps({"id": mid, "method": method, "params": params}))
        while True:
            m = json.loads(self.ws.recv())
            if m.get("id") == mid:
                if "error" in m:
                    raise Fail("%s: %s" % (method, m["error"]))
                return m.get("result", {})

    def js(self, expr):
        """The value of a JavaScript expression in the page (awaited)."""
        r = self.send("Runtime.evaluate", expression=expr, returnByValue=True, awaitPromise=True)
        if "exceptionDetails" in r:
            raise Fail("page script failed: %s: %s" % (expr, r["exceptionDetails"]))
        return r.get("result", {}).get("value")

    def data(self, name):
        return self.js("(document.body && document.body.dataset[%s]) || ''" % json.dumps(name))

    def wait(self, what, pred, timeout=fe.WAIT_S):
        return fe.wait_for(what, pred, timeout=timeout, step=0.2)

    def navigate(self, url):
        self.send("Page.navigate", url=url)

    def screenshot(self, path):
        r = self.send("Page.captureScreenshot", format="png")
        with open(path, "wb") as f:
            f.write(base64.b64decode(r["data"]))
        print("  screenshot " + path)


def find_chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        p = shutil.which(name)
        if p:
            return p
    return None


class Browser:
    def __init__(self, exe, work):
        self.profile = tempfile.mkdtemp(prefix="chromium-", dir=work)
        self.log = os.path.join(work, "chromium.log")
        cmd = [exe, "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
               "--no-first-run", "--no-default-browser-check", "--disable-extensions",
               "--disable-background-networking", "--disable-sync", "--mute-audio",
               "--hide-scrollbars", "--window-size=1280,900", "--remote-debugging-port=0",
               "--remote-debugging-address=127.0.0.1", "--user-data-dir=" + self.profile,
               "about:blank"]
        self.proc = subprocess.Popen(cmd, stdout=open(self.log, "w"), stderr=subprocess.STDOUT)
        port_file = os.path.join(self.profile, "DevToolsActivePort")
        fe.wait_for("chromium's DevTools port", lambda: os.path.exists(port_file) and
                    open(port_file).read().count("\n") >= 1, timeout=fe.WAIT_S)
        self.port = int(open(port_file).read().split("\n")[0])

        def page():
            st, _, body = http("GET", "http://127.0.0.1:%d/json/list" % self.port)
            if st != 200:
                return None
            pages = [t for t in json.loads(body) if t.get("type") == "page"]
            return pages[0]["webSocketDebuggerUrl"] if pages else None
        self.page = DevTools(fe.wait_for("a chromium page", page))
        self.page.send("Page.enable")
        self.page.send("Runtime.enable")

    def close(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        shutil.rmtree(self.profile, ignore_errors=True)


# ------------------------------------------------------------------ cases

def login(page, token):
    page.wait("the login box", lambda: page.data("view") == "login")
    page.js("document.getElementById('token').value = %s; "
            "document.getElementById('login-button').click(); true" % json.dumps(token))


def case_dashboard():
    exe = find_chromium()
    if not exe:
        print("SKIP: no chromium (deploy/install-deps.sh installs it)")
        sys.exit(SKIP)
    shots = os.environ.get("RELIEF_DASHBOARD_SCREENSHOTS")  # the README's pictures
    if shots:
        os.makedirs(shots, exist_ok=True)
    with Cluster("dashboard", client_token=TOKEN, worker_token="dashboard-worker-token") as c:
        c.start_coordinator()
        # A job slow enough to watch: 512 x 512 at 64 samples per pixel, 256
        # tiles, one worker of one thread. It is cancelled once seen growing.
        scene = fe.make_scene(os.path.join(c.dir, "wave-512.json"), 512, 32, spp=64)
        jid = c.submit(scene)
        c.start_worker(threads=1, name="dash-worker")
        b = Browser(exe, c.dir)
        try:
            page = b.page
            # Without a token: the login box, nothing else.
            page.navigate(c.url + "/")
            page.wait("the login box", lambda: page.data("view") == "login")
            check(page.js("document.getElementById('jobs').hidden") is True,
                  "the job list is shown without a token")
            # A wrong token is refused by the API, and the box stays.
            login(page, "not-the-token")
            page.wait("the wrong token refused", lambda: page.data("loginError") == "refused")
            check(page.data("view") == "login", "a wrong token left the login box")
            check(page.js("sessionStorage.length") == 0, "a refused token was kept")
            # The right token: the job list, with the job running.
            login(page, TOKEN)
            page.wait("the job list with the job running",
                      lambda: page.data("view") == "jobs" and
                      (jid + ":running") in page.data("jobStates").split())
            if shots:
                page.screenshot(os.path.join(shots, "dashboard-jobs.png"))
            # The token lives in sessionStorage only.
            check(TOKEN not in page.js("location.href"), "the token is in the URL")
            check(page.js("document.cookie") == "", "the page set a cookie")
            check(page.js("sessionStorage.getItem('relief.client_token')") == TOKEN,
                  "the token is not in sessionStorage")
            # The job page: the preview appears, then grows.
            page.js("location.hash = '#/job/%s'; true" % jid)
            first = page.wait("the preview to appear", lambda: int(page.data("previewTiles") or 0))
            page.wait("the preview to grow", lambda: int(page.data("previewTiles") or 0) > first)
            check(page.js("document.getElementById('preview').naturalWidth") == 512,
                  "the preview image is not the job's 512 x 512 image")
            tiles = page.js("document.querySelectorAll('#tilemap .tile').length")
            check(tiles == 256, "the tile map has %s tiles, not 256" % tiles)
            # A done tile's title names the worker that rendered it.
            page.wait("a done tile titled with its worker", lambda: "by dash-worker" in (page.js(
                "(document.querySelector('#tilemap .tile.done') || {}).title || ''")))
            print("  preview grew from %d to %s tiles" % (first, page.data("previewTiles")))
            if shots:
                page.wait("more tiles", lambda: int(page.data("previewTiles") or 0) >= 140)
                page.screenshot(os.path.join(shots, "dashboard-job.png"))
            # The worker list shows the worker and its tile.
            page.js("location.hash = '#/workers'; true")
            page.wait("the worker list", lambda: page.data("view") == "workers" and
                      int(page.data("workers") or 0) == 1)
            check("dash-worker" in page.js("document.getElementById('workers-table').innerText"),
                  "the worker list does not name the worker")
            if shots:
                page.screenshot(os.path.join(shots, "dashboard-workers.png"))
            # Cancel from the job page.
            page.js("location.hash = '#/job/%s'; true" % jid)
            page.wait("the job page", lambda: page.data("view") == "job" and
                      page.data("jobId") == jid)
            page.wait("the cancel button", lambda: page.js(
                "!document.getElementById('cancel').hidden"))
            page.js("document.getElementById('cancel').click(); true")
            page.wait("the page to show the job cancelled",
                      lambda: page.data("jobState") == "cancelled")
            check(c.job(jid)["state"] == "cancelled", "the API does not say cancelled")
            check(page.data("lastAction") == "cancel:ok", "cancel: " + page.data("lastAction"))
            # A frame sequence: the frame picker lists its frames, and each frame's
            # preview and tile map are that frame's.
            anim = json.load(open(os.path.join(fe.ARGS.source, "scenes", "wave-anim.json")))
            anim["camera"]["width"] = anim["camera"]["height"] = 32
            anim["render"]["tile"] = 16
            anim["frames"]["end"] = 3
            for sh in anim["shaders"].values():
                sh["path"] = os.path.join(fe.ARGS.source, "scenes", sh["path"])
            anim_path = os.path.join(c.dir, "anim.json")
            with open(anim_path, "w") as fh:
                json.dump(anim, fh)
            fid = c.submit(anim_path)
            c.wait_state(fid)
            page.js("location.hash = '#/job/%s'; true" % fid)
            page.wait("the sequence's page", lambda: page.data("jobId") == fid and
                      page.js("document.getElementById('frame').options.length") == 3)
            page.js("var s = document.getElementById('frame'); s.value = '3'; "
                    "s.dispatchEvent(new Event('change')); true")
            page.wait("frame 3's preview", lambda: "frame 3" in page.js(
                "document.getElementById('preview-caption').textContent") and
                page.data("previewTiles") == "4")
            check(page.js("document.querySelectorAll('#tilemap .tile').length") == 4,
                  "the tile map of frame 3 does not have its 4 tiles")
            # A token that stops working (a new one deployed) brings the box back.
            page.js("sessionStorage.setItem('relief.client_token', 'stale'); location.reload(); "
                    "true")
            page.wait("the stale token refused", lambda: page.data("view") == "login" and
                      page.data("loginError") == "refused")
            print("  login refused a wrong token; the job list, preview, worker list and "
                  "cancel work in chromium")
        finally:
            b.close()


def main():
    return fe.run_cases(globals())


if __name__ == "__main__":
    sys.exit(main())
