#!/usr/bin/env python3
"""The core's layers stay layered: every #include "core/LAYER/..." in a layer, in the server and
in the client names a layer its CMake target links (core/CMakeLists.txt is the one statement of
the graph; a header-only use across layers would otherwise go unnoticed, since every target sees
the whole source tree). Also: no gRPC or protobuf include in core/.

Usage: layering_test.py SOURCE_DIR
"""
import pathlib
import re
import sys

root = pathlib.Path(sys.argv[1])
cmake = (root / "core" / "CMakeLists.txt").read_text()

# astroconv_layer(NAME SOURCES ... PUBLIC astroconv::a astroconv::b PRIVATE ...)
direct = {}
for m in re.finditer(r"astroconv_layer\((\w+)(.*?)\)", cmake, re.S):
    name, body = m.group(1), m.group(2)
    public = re.search(r"PUBLIC(.*?)(PRIVATE|$)", body, re.S)
    direct[name] = set(re.findall(r"astroconv::(\w+)", public.group(1))) if public else set()
if set(direct) != {d.name for d in (root / "core").iterdir() if d.is_dir()}:
    sys.exit(f"layers in core/CMakeLists.txt {sorted(direct)} differ from core/'s folders")


def closure(names):
    seen, todo = set(), list(names)
    while todo:
        n = todo.pop()
        if n not in seen:
            seen.add(n)
            todo.extend(direct[n])
    return seen


def links(cmake_file, target):
    text = cmake_file.read_text()
    m = re.search(r"target_link_libraries\(" + target + r"\b(.*?)\)", text, re.S)
    return set(re.findall(r"astroconv::(\w+)", m.group(1)))


INCLUDE = re.compile(r'#include "core/(\w+)/')
failures = []


def check(files, allowed, who):
    for f in files:
        for n, line in enumerate(f.read_text().splitlines(), 1):
            m = INCLUDE.match(line)
            if m and m.group(1) not in allowed:
                failures.append(f"{f.relative_to(root)}:{n}: {who} may not include core/{m.group(1)} "
                                f"(it links {sorted(allowed)})")
            if who.startswith("core/") and re.match(r'#include "(grpc|grpcpp|google/protobuf|astroconv/v1)', line):
                failures.append(f"{f.relative_to(root)}:{n}: gRPC or protobuf in the core")


def sources(folder):
    return sorted(p for p in folder.rglob("*") if p.suffix in (".h", ".cc"))


for layer in direct:
    check(sources(root / "core" / layer), closure({layer}), f"core/{layer}")
server_links = links(root / "server" / "CMakeLists.txt", "astroconv_server")
check(sources(root / "server"), closure(server_links), "server/")
client_links = links(root / "client" / "CMakeLists.txt", "astroconv_client")
check(sources(root / "client"), closure(client_links), "client/")
for forbidden in ("data", "learn", "sim", "proof"):
    if forbidden in closure(server_links):
        failures.append(f"the server links core/{forbidden} (HDF5, libsvm or the simulator)")

for f in failures:
    print(f)
print(f"layering: {len(direct)} layers, server links {sorted(closure(server_links))}, "
      f"client links {sorted(closure(client_links))}: {len(failures)} violations")
sys.exit(1 if failures else 0)
