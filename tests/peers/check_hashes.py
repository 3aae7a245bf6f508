#!/usr/bin/env python3
"""Third-party check of the REP-2011 type hashes in a trifuse bag directory.

usage: check_hashes.py BAGDIR
rosbags reads metadata.yaml (each topic's type_description_hash) and computes the RIHS01
hash of each type on its own: the ROS 2 Jazzy type store for the standard types, and the
bag's own message definition for the rest (trifuse_msgs). Every topic must have a hash,
and it must equal rosbags'. Prints one line per topic; exits non-zero on a mismatch."""
import sys
from pathlib import Path

from rosbags.rosbag2 import Reader
from ruamel.yaml import YAML
from rosbags.typesys import Stores, get_typestore, get_types_from_msg


def main():
    bag = Path(sys.argv[1])
    store = get_typestore(Stores.ROS2_JAZZY)
    bad = []
    version = YAML(typ="safe").load((bag / "metadata.yaml").read_text())[
        "rosbag2_bagfile_information"]["version"]
    if version < 8:
        bad.append(f"metadata.yaml version {version} has no type hashes")
    with Reader(bag) as reader:
        conns = list(reader.connections)
        for conn in conns:
            if conn.msgtype not in store.types:
                store.register(get_types_from_msg(conn.msgdef.data, conn.msgtype))
            want = store.hash_rihs01(conn.msgtype)
            line = f"{conn.topic} {conn.msgtype} {conn.digest}"
            print(line + ("" if conn.digest == want else f" != rosbags {want}"))
            if conn.digest != want:
                bad.append(line)
    if bad:
        print("check_hashes: FAIL: " + "; ".join(bad), file=sys.stderr)
        sys.exit(1)
    print(f"check_hashes: {len(conns)} topics, hashes equal rosbags'")


if __name__ == "__main__":
    main()
