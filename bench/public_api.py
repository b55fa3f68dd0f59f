#!/usr/bin/env python3
"""Counts the public items of the talus crate that rustdoc documents: top-level items (all.html),
and with them the inherent methods, associated items, fields and variants on their pages (trait
implementations left out). `cargo doc --release --no-deps && python3 bench/public_api.py target/doc`."""
import re, sys, pathlib
doc = pathlib.Path(sys.argv[1]) / "talus"
s = (doc / "all.html").read_text()
items = re.findall(r'<li><a href="([^"]+)">', s)
members = 0
for h in items:
    page = (doc / h).read_text()
    # inherent members only: trait implementations (Clone, Debug, Serialize…) come after these headings
    for marker in ('id="trait-implementations"', 'id="synthetic-implementations"', 'id="blanket-implementations"'):
        page = page.split(marker)[0]
    members += len(set(re.findall(r'id="((?:method|tymethod|structfield|variant|associatedconstant|associatedtype)\.[^"]+)"', page)))
print(f"{len(items)} items, {members} members, {len(items) + members} in all")
