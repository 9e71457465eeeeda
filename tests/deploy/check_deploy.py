#!/usr/bin/python3
"""Checks the deployment files against the binaries they run.

Every manifest in deploy/k8s/ must parse as YAML (PyYAML, Debian's
python3-yaml); every systemd unit in deploy/systemd/ must parse; and every
--flag and RELIEF_* environment variable they hand to relief-coordinator or
relief-worker must be one that binary's --help lists. The worker's probe
paths are checked against a real relief-worker --health-listen, and the
Containerfile must ship the three binaries.

    check_deploy.py --bin build/bin --source .
"""

import argparse
import glob
import os
import re
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request

import yaml

FAILS = []


def fail(msg):
    FAILS.append(msg)
    print("FAIL: " + msg)


def help_of(binary):
    r = subprocess.run([binary, "--help"], capture_output=True, text=True, timeout=30)
    text = r.stdout + r.stderr
    flags = set(re.findall(r"(--[a-z][a-z0-9-]*)", text))
    envs = set(re.findall(r"(RELIEF_[A-Z_]+)", text))
    return flags, envs


def check_command(where, argv, known, env_names=()):
    """argv: the container's command + args (or an ExecStart split)."""
    if not argv:
        fail(where + ": no command")
        return None
    exe = os.path.basename(argv[0])
    if exe not in known:
        fail("%s: runs %s, not a relief binary" % (where, argv[0]))
        return None
    flags, envs = known[exe]
    for a in argv[1:]:
        if a.startswith("--"):
            f = a.split("=", 1)[0]
            if f not in flags:
                fail("%s: %s does not accept %s" % (where, exe, f))
    for a in argv:
        for v in re.findall(r"\$\{?(RELIEF_[A-Z_]+)", a):
            if v not in envs:
                fail("%s: %s does not read %s" % (where, exe, v))
    for e in env_names:
        if e.startswith("RELIEF_") and e not in envs:
            fail("%s: %s does not read the environment variable %s" % (where, exe, e))
    return exe


def containers(doc):
    spec = doc.get("spec", {}).get("template", {}).get("spec", {})
    return spec.get("containers", []), spec


def parse_unit(path):
    sections, cur = {}, None
    for n, raw in enumerate(open(path), 1):
        line = raw.strip()
        if not line or line[0] in "#;":
            continue
        if line.startswith("[") and line.endswith("]"):
            cur = line[1:-1]
            sections.setdefault(cur, {})
            continue
        if "=" not in line or cur is None:
            raise ValueError("%s:%d: not a key=value line: %r" % (path, n, line))
        k, v = line.split("=", 1)
        sections[cur].setdefault(k.strip(), []).append(v.strip())
    return sections


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def get(url):
    try:
        with urllib.request.urlopen(url, timeout=5) as r:
            return r.status
    except urllib.error.HTTPError as e:
        return e.code
    except OSError:
        return 0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--source", required=True)
    a = ap.parse_args()
    known = {b: help_of(os.path.join(a.bin, b)) for b in ("relief-coordinator", "relief-worker")}
    for b, (flags, envs) in known.items():
        print("%s: %d flags, env %s" % (b, len(flags), sorted(envs)))
    deploy = os.path.join(a.source, "deploy")

    # ---- Kubernetes
    manifests = sorted(glob.glob(os.path.join(deploy, "k8s", "*.yaml")))
    if not manifests:
        fail("no manifests in deploy/k8s")
    docs = []
    for m in manifests:
        try:
            docs += [(os.path.basename(m), d) for d in yaml.safe_load_all(open(m)) if d]
        except yaml.YAMLError as e:
            fail("%s: %s" % (m, e))
    kinds = {}
    for name, d in docs:
        if "kind" in d:
            kinds.setdefault(d["kind"], []).append(d)
            if "apiVersion" not in d or "name" not in d.get("metadata", {}):
                fail("%s: %s without apiVersion or metadata.name" % (name, d["kind"]))
    secrets = {s["metadata"]["name"]: set((s.get("stringData") or {}).keys()) |
               set((s.get("data") or {}).keys()) for s in kinds.get("Secret", [])}
    pvcs = {p["metadata"]["name"] for p in kinds.get("PersistentVolumeClaim", [])}
    deployments = {d["metadata"]["name"]: d for d in kinds.get("Deployment", [])}
    probe_paths = {}
    for dname, d in deployments.items():
        cs, pod = containers(d)
        for c in cs:
            where = "Deployment %s container %s" % (dname, c.get("name"))
            env = [e["name"] for e in c.get("env", [])]
            exe = check_command(where, list(c.get("command", [])) + list(c.get("args", [])),
                                known, env)
            for e in c.get("env", []):
                ref = e.get("valueFrom", {}).get("secretKeyRef")
                if ref and ref.get("key") not in secrets.get(ref.get("name"), set()):
                    fail("%s: env %s names a missing secret key %s/%s" % (where, e["name"],
                                                                          ref.get("name"),
                                                                          ref.get("key")))
            ports = {p.get("name"): p.get("containerPort") for p in c.get("ports", [])}
            for probe in ("livenessProbe", "readinessProbe"):
                p = c.get(probe)
                if not p or "httpGet" not in p:
                    fail("%s: no HTTP %s" % (where, probe))
                    continue
                port = p["httpGet"].get("port")
                if isinstance(port, str) and port not in ports:
                    fail("%s: %s uses port %s, not declared" % (where, probe, port))
                probe_paths.setdefault(exe, set()).add(p["httpGet"].get("path"))
            if exe == "relief-worker":
                args = list(c.get("args", []))
                if "--health-listen" not in args:
                    fail(where + ": probes need --health-listen")
                else:
                    hl = args[args.index("--health-listen") + 1]
                    if int(hl.rsplit(":", 1)[1]) not in ports.values():
                        fail(where + ": --health-listen %s is not a container port" % hl)
                pre = c.get("lifecycle", {}).get("preStop", {}).get("exec", {}).get("command")
                if not pre or "TERM" not in " ".join(pre):
                    fail(where + ": preStop does not drain with SIGTERM")
        for v in pod.get("volumes", []):
            claim = v.get("persistentVolumeClaim", {}).get("claimName")
            if claim and claim not in pvcs:
                fail("Deployment %s: PVC %s is not defined" % (dname, claim))
    co = deployments.get("relief-coordinator")
    if not co:
        fail("no relief-coordinator Deployment")
    else:
        if co["spec"].get("replicas") != 1:
            fail("the coordinator must have replicas: 1")
        if co["spec"].get("strategy", {}).get("type") != "Recreate":
            fail("the coordinator must use strategy Recreate")
    if "relief-worker" not in deployments:
        fail("no relief-worker Deployment")
    for h in kinds.get("HorizontalPodAutoscaler", []):
        ref = h["spec"]["scaleTargetRef"]["name"]
        if ref not in deployments:
            fail("HPA %s scales %s, which is not defined" % (h["metadata"]["name"], ref))
    if not kinds.get("Service"):
        fail("no Service for the coordinator")

    # The worker's probe paths, asked of a real worker (no coordinator: it
    # keeps retrying, alive but not ready).
    port = free_port()
    w = subprocess.Popen([os.path.join(a.bin, "relief-worker"), "--coordinator",
                          "http://127.0.0.1:1", "--health-listen", "127.0.0.1:%d" % port],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        url = "http://127.0.0.1:%d" % port
        for _ in range(200):
            if get(url + "/healthz"):
                break
            time.sleep(0.05)
        for path in sorted(probe_paths.get("relief-worker", set())):
            st = get(url + path)
            if st not in (200, 503):
                fail("relief-worker does not serve the probe path %s (HTTP %d)" % (path, st))
        if get(url + "/healthz") != 200:
            fail("relief-worker /healthz is not 200 while it runs")
        if get(url + "/readyz") != 503:
            fail("relief-worker /readyz is 200 before it registered")
    finally:
        w.terminate()
        w.wait(timeout=30)
        if w.returncode != 0:
            fail("relief-worker exited %d on SIGTERM (want 0)" % w.returncode)

    # ---- systemd
    units = sorted(glob.glob(os.path.join(deploy, "systemd", "*.service")))
    if len(units) < 2:
        fail("want relief-coordinator.service and relief-worker.service")
    env_file_vars = set()
    for ex in glob.glob(os.path.join(deploy, "systemd", "*.env*")):
        for line in open(ex):
            line = line.strip()
            if line and not line.startswith("#") and "=" in line:
                env_file_vars.add(line.split("=", 1)[0])
    for u in units:
        name = os.path.basename(u)
        try:
            s = parse_unit(u)
        except ValueError as e:
            fail(str(e))
            continue
        svc = s.get("Service", {})
        for key, want in (("Restart", "on-failure"), ("KillSignal", "SIGTERM"),
                          ("EnvironmentFile", "/etc/relief/relief.env")):
            if want not in svc.get(key, []):
                fail("%s: %s=%s missing" % (name, key, want))
        if not svc.get("TimeoutStopSec"):
            fail(name + ": no TimeoutStopSec")
        if "Install" not in s or "Unit" not in s:
            fail(name + ": [Unit] and [Install] sections wanted")
        for line in svc.get("ExecStart", []):
            check_command(name, line.split(), known)
            for v in re.findall(r"\$\{?(RELIEF_[A-Z_]+)", line):
                if v not in env_file_vars:
                    fail("%s: ExecStart uses %s, which relief.env.example does not set" % (name, v))
    # Every variable of the example env file is read by some binary.
    all_envs = set().union(*(e for _, e in known.values()))
    for v in env_file_vars:
        if v not in all_envs:
            fail("relief.env.example sets %s, which no binary reads" % v)

    # ---- Containerfile
    cf = open(os.path.join(deploy, "Containerfile")).read()
    for b in ("relief", "relief-coordinator", "relief-worker"):
        if "/build/bin/%s " % b not in cf and "/build/bin/%s\n" % b not in cf:
            fail("Containerfile does not ship %s" % b)
    if "install-deps.sh" not in cf or "bookworm" not in cf:
        fail("Containerfile: build with deploy/install-deps.sh on Debian bookworm")
    if len(re.findall(r"^FROM ", cf, re.M)) < 2:
        fail("Containerfile is not multi-stage")

    print("%d manifests (%d documents), %d units checked" % (len(manifests), len(docs),
                                                           len(units)))
    if FAILS:
        print("%d problem(s)" % len(FAILS))
        return 1
    print("PASS")
    return 0


if __name__ == "__main__":
    sys.exit(main())
