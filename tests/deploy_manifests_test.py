#!/usr/bin/python3
"""Checks deploy/kubernetes/ against the rest of the project: every manifest parses, the
kustomization lists them all, the probes are gRPC probes on the server's gRPC port (the
readiness one on astroconv's own service name, read from the .proto), the image, ports and user
agree with docker/Dockerfile, the ConfigMap's variables are real server flags (asked from
`astroconv-server --help`), selectors and references resolve, and the training Job only uses
files the image contains. Usage: deploy_manifests_test.py SOURCE_DIR BIN_DIR"""

import glob
import os
import re
import subprocess
import sys

import yaml

SRC, BIN = sys.argv[1], sys.argv[2]
K8S = os.path.join(SRC, "deploy", "kubernetes")
failures = []
checks = 0


def check(name, ok):
    global checks
    checks += 1
    print(("PASS " if ok else "FAIL ") + name)
    if not ok:
        failures.append(name)


docs = {}
for path in sorted(glob.glob(os.path.join(K8S, "*.yaml"))):
    with open(path) as f:
        try:
            docs[os.path.basename(path)] = [d for d in yaml.safe_load_all(f) if d is not None]
        except yaml.YAMLError as e:
            check(f"{os.path.basename(path)} parses ({e})", False)
check("every manifest parses", len(docs) == len(glob.glob(os.path.join(K8S, "*.yaml"))))

kustomization = docs.pop("kustomization.yaml")[0]
check("the kustomization lists every manifest", sorted(kustomization["resources"]) == sorted(docs))
objects = {(d["kind"], d["metadata"]["name"]): d for ds in docs.values() for d in ds}
for d in [d for ds in docs.values() for d in ds]:
    check(f"{d['kind']}/{d['metadata']['name']} has apiVersion, kind, metadata.name",
          bool(d.get("apiVersion")) and bool(d.get("kind")) and bool(d["metadata"].get("name")))

dockerfile = open(os.path.join(SRC, "docker", "Dockerfile")).read()
exposed = sorted(int(p) for line in re.findall(r"^EXPOSE (.+)$", dockerfile, re.M) for p in line.split())
user = re.search(r"^USER (\d+):(\d+)", dockerfile, re.M)
proto = open(os.path.join(SRC, "proto", "astroconv", "v1", "convergence.proto")).read()
service_name = re.search(r"^package (\S+);", proto, re.M).group(1) + "." + re.search(r"^service (\w+)", proto, re.M).group(1)

dep = objects[("Deployment", "astroconv-predictor")]
pod = dep["spec"]["template"]["spec"]
c = pod["containers"][0]
ports = {p["name"]: p["containerPort"] for p in c["ports"]}
check("container ports are the Dockerfile's EXPOSE", sorted(ports.values()) == exposed)
check("image is the kustomization's image", c["image"].split(":")[0] == kustomization["images"][0]["name"])
for probe in ("startupProbe", "readinessProbe", "livenessProbe"):
    p = c.get(probe, {})
    check(f"{probe} is a gRPC probe on the gRPC port", "grpc" in p and p["grpc"]["port"] == ports["grpc"])
check("readiness asks for astroconv's service by its .proto name", c["readinessProbe"]["grpc"].get("service") == service_name)
sc, csc = pod["securityContext"], c["securityContext"]
check("pod runs as the Dockerfile's non-root user", sc["runAsNonRoot"] and user and sc["runAsUser"] == int(user.group(1)) and sc["runAsGroup"] == int(user.group(2)))
check("container: no privilege escalation, read-only root, no capabilities",
      csc["allowPrivilegeEscalation"] is False and csc["readOnlyRootFilesystem"] is True and csc["capabilities"]["drop"] == ["ALL"])
check("resources: requests and limits for cpu and memory",
      all(k in c["resources"][w] for w in ("requests", "limits") for k in ("cpu", "memory")))
check("selector matches the pod labels",
      dep["spec"]["selector"]["matchLabels"].items() <= dep["spec"]["template"]["metadata"]["labels"].items())

cm = objects[("ConfigMap", c["envFrom"][0]["configMapRef"]["name"])]
help_text = subprocess.run([os.path.join(BIN, "astroconv-server"), "--help"], capture_output=True, text=True).stdout
for key in cm["data"]:
    flag = "--" + key[len("ASTROCONV_"):].lower().replace("_", "-")
    check(f"ConfigMap {key} is the server flag {flag}", key.startswith("ASTROCONV_") and re.search(r"^\s+" + re.escape(flag) + r"\b", help_text, re.M) is not None)
listen_port = int(cm["data"]["ASTROCONV_LISTEN"].rsplit(":", 1)[1])
metrics_port = int(cm["data"]["ASTROCONV_METRICS_LISTEN"].rsplit(":", 1)[1])
check("the server listens on the probed gRPC port", listen_port == ports["grpc"])
check("metrics on the metrics port", metrics_port == ports["metrics"] and dep["spec"]["template"]["metadata"]["annotations"]["prometheus.io/port"] == str(metrics_port))
check("the pod's grace period covers the server's shutdown grace",
      pod["terminationGracePeriodSeconds"] > float(cm["data"].get("ASTROCONV_SHUTDOWN_GRACE", "10")))
check("the served bundle is on the mounted models volume",
      any(cm["data"]["ASTROCONV_MODELS"].startswith(m["mountPath"] + "/") for m in c["volumeMounts"]))

svc = objects[("Service", "astroconv-predictor")]
check("service selects the predictor pods", svc["spec"]["selector"].items() <= dep["spec"]["template"]["metadata"]["labels"].items())
check("service target ports are named container ports", all(p["targetPort"] in ports for p in svc["spec"]["ports"]))
pdb = objects[("PodDisruptionBudget", "astroconv-predictor")]
check("PDB selects the predictor and keeps one up",
      pdb["spec"]["selector"]["matchLabels"] == dep["spec"]["selector"]["matchLabels"] and pdb["spec"]["minAvailable"] >= 1)
hpa = objects[("HorizontalPodAutoscaler", "astroconv-predictor")]
check("HPA scales the Deployment", hpa["spec"]["scaleTargetRef"]["name"] == dep["metadata"]["name"]
      and hpa["spec"]["minReplicas"] <= dep["spec"]["replicas"] <= hpa["spec"]["maxReplicas"])
claims = {name for (kind, name) in objects if kind == "PersistentVolumeClaim"}
job = objects[("Job", "astroconv-train")]
volumes = pod["volumes"] + job["spec"]["template"]["spec"]["volumes"]
check("every volume's claim exists", all(v["persistentVolumeClaim"]["claimName"] in claims for v in volumes))
script = " ".join(job["spec"]["template"]["spec"]["containers"][0]["args"])
for path in re.findall(r"/opt/astroconv/models/(\S+)", script):
    check(f"the Job's {path} is in the image (models/)", os.path.exists(os.path.join(SRC, "models", path)) and "models/*.csv" in dockerfile)
check("the Job makes the bundle current by rename", "mv /models/.current.tmp " + cm["data"]["ASTROCONV_MODELS"] in script)
for sub in re.findall(r"astroconv (\w+)", script):
    r = subprocess.run([os.path.join(BIN, "astroconv"), sub, "--help"], capture_output=True, text=True)
    check(f"the Job's `astroconv {sub}` exists", r.returncode == 0)

# docker/compose.yaml: the predictor beside the stand-in scheduler.
compose = yaml.safe_load(open(os.path.join(SRC, "docker", "compose.yaml")))
svcs = compose["services"]
pred, sched = svcs["predictor"], svcs["scheduler"]
check("compose: predictor health check is the client's health call",
      pred["healthcheck"]["test"][:2] == ["CMD", "astroconv-client"] and pred["healthcheck"]["test"][-1] == "health")
check("compose: restart policy and read-only root for every long-running service",
      all(svcs[n].get("restart") in ("unless-stopped", "always") and svcs[n].get("read_only") is True for n in ("predictor", "scheduler")))
check("compose: the bundle comes from a volume, read-only",
      any(v.startswith("models:/models") and v.endswith(":ro") for v in pred["volumes"]) and "models" in compose["volumes"])
check("compose: the predictor serves the volume's bundle", pred["environment"]["ASTROCONV_MODELS"].startswith("/models/"))
check("compose: the ports are the Dockerfile's EXPOSE", sorted(int(p.split(":")[1]) for p in pred["ports"]) == exposed)
check("compose: the scheduler waits for a healthy predictor and calls it through the client",
      sched["depends_on"]["predictor"]["condition"] == "service_healthy"
      and sched["environment"]["ASTROCONV_TARGET"] == "predictor:" + str(ports["grpc"])
      and "astroconv-client predict" in " ".join(sched["command"]))

print(f"{checks - len(failures)} passed, {len(failures)} failed")
sys.exit(1 if failures else 0)
