"""Fuzzed URDF files: mutations of the XML tree (links, joints, attributes) and of its bytes.

:func:`urdf_case` gives the bytes of one case from its id alone (seeded).
"""

from __future__ import annotations

import codecs
import copy
import random
import xml.etree.ElementTree as ET

from rtdic.errors import shown
from tests.fuzz.cases import near_miss
from tests.fuzz.config_mutations import t_bytes, t_truncate

# ----------------------------------------------------------------------------- URDFs
ATTR_VALUES = (
    "nan", "inf", "-inf", "1e309", "-1", "0", "", "1 2", "a", "0 0 1e-300", "1e-300 0 0",
    "x" * 5000, "1 2 3 4", "0 0 0", "1e300 1e300 1e300", "-0", "0x10", "1,2,3", " 1  2   3 ",
    "+1e+3 2 3", "\t", "\u00e9", "nan nan nan", "1e-320 0 0", "1e200", "-1e200 0 0", "  ",
    "0 0 1", "1 0 0", "joint1", "link1", "tip", "base_link", "revolute", "fixed",
)
JOINT_TYPES = ("floating", "planar", "fixed", "prismatic", "continuous", "revolute", "",
               "REVOLUTE", "revolute ", "spherical", "ball", "x" * 300)


def _parents(root: ET.Element) -> dict[ET.Element, ET.Element]:
    return {c: p for p in root.iter() for c in p}


def _named(root: ET.Element, tag: str) -> list[ET.Element]:
    return [e for e in root if e.tag == tag]


def _names(root: ET.Element, tag: str) -> list[str]:
    return [e.get("name", "") for e in _named(root, tag)]


def x_delete_element(root: ET.Element, rng: random.Random) -> str:
    parents = _parents(root)
    el = rng.choice(list(parents))
    parents[el].remove(el)
    return f"delete <{el.tag} {el.attrib}>"


def _attributes(root: ET.Element) -> list[tuple[ET.Element, str]]:
    return [(e, k) for e in root.iter() for k in e.attrib]


def x_delete_attribute(root: ET.Element, rng: random.Random) -> str:
    el, key = rng.choice(_attributes(root))
    del el.attrib[key]
    return f"delete {key} of <{el.tag}>"


def x_attribute(root: ET.Element, rng: random.Random) -> str:
    el, key = rng.choice(_attributes(root))
    el.set(key, rng.choice(ATTR_VALUES))
    return f"<{el.tag}> {key}={shown(el.get(key))}"


def x_joint_type(root: ET.Element, rng: random.Random) -> str:
    joint = rng.choice(_named(root, "joint"))
    joint.set("type", rng.choice(JOINT_TYPES))
    return f"joint {joint.get('name')} type={shown(joint.get('type'))}"


def x_mimic(root: ET.Element, rng: random.Random) -> str:
    joint = rng.choice(_named(root, "joint"))
    attrs = {"joint": rng.choice([*_names(root, "joint"), "nope", ""])}
    for key in ("multiplier", "offset"):
        if rng.random() < 0.6:
            attrs[key] = rng.choice(("1", "-1", "0", "nan", "1e300", "a"))
    ET.SubElement(joint, "mimic", attrs)
    return f"mimic in {joint.get('name')}: {attrs}"


def x_duplicate(root: ET.Element, rng: random.Random) -> str:
    el = rng.choice(_named(root, "link") + _named(root, "joint"))
    root.insert(rng.randint(0, len(root)), copy.deepcopy(el))
    return f"duplicate <{el.tag} {el.get('name')}>"


def _link_elements(parent: str, child: str, name: str, kind: str) -> ET.Element:
    joint = ET.Element("joint", {"name": name, "type": kind})
    ET.SubElement(joint, "parent", {"link": parent})
    ET.SubElement(joint, "child", {"link": child})
    ET.SubElement(joint, "origin", {"xyz": "0.1 0 0", "rpy": "0 0 0"})
    ET.SubElement(joint, "axis", {"xyz": "0 0 1"})
    ET.SubElement(joint, "limit", {"lower": "-1", "upper": "1", "effort": "1", "velocity": "1"})
    return joint


def x_cycle(root: ET.Element, rng: random.Random) -> str:
    links = _names(root, "link")
    joints = _named(root, "joint")
    r = rng.random()
    if r < 0.4:  # a second parent for a link: a loop
        a, b = rng.choice(links), rng.choice(links)
        root.append(_link_elements(a, b, "loop", rng.choice(("revolute", "fixed"))))
        return f"joint loop {a} -> {b}"
    joint = rng.choice(joints)
    tag = "parent" if r < 0.7 else "child"
    ref = joint.find(tag)
    if ref is None:
        return "skip: no parent/child"
    ref.set("link", rng.choice(links))
    return f"{joint.get('name')} {tag} -> {ref.get('link')}"


def x_rename_link(root: ET.Element, rng: random.Random) -> str:
    link = rng.choice(_named(root, "link"))
    old = link.get("name", "")
    link.set("name", near_miss(old, rng))
    return f"rename link {old} -> {link.get('name')}"


def x_chain(root: ET.Element, rng: random.Random) -> str:
    n = rng.choice((5, 60, 400, 1001, 5000))
    kind = rng.choice(("fixed", "revolute", "continuous", "prismatic"))
    parent = rng.choice(_names(root, "link"))
    for k in range(n):
        child = f"extra{k}"
        root.append(ET.Element("link", {"name": child}))
        inertial = ET.SubElement(root[-1], "inertial")
        ET.SubElement(inertial, "mass", {"value": "0.1"})
        ET.SubElement(inertial, "inertia", {"ixx": "1e-3", "iyy": "1e-3", "izz": "1e-3",
                                            "ixy": "0", "ixz": "0", "iyz": "0"})
        root.append(_link_elements(parent, child, f"extra_joint{k}", kind))
        parent = child
    return f"chain of {n} {kind} joints"


def x_foreign(root: ET.Element, rng: random.Random) -> str:
    target = rng.choice(list(root.iter()))
    tag = rng.choice(("robot", "link", "joint", "inertial", "gazebo", "transmission", "xacro:if",
                      "{urn:x}link", "mass", "origin"))
    ET.SubElement(target, tag, {"name": rng.choice(("", "tip", "joint1", "n"))})
    return f"add <{tag}> inside <{target.tag}>"


def x_root(root: ET.Element, rng: random.Random) -> str:
    r = rng.random()
    if r < 0.3:
        root.tag = rng.choice(("robt", "{urn:x}robot", "ROBOT", "sdf"))
        return f"root tag {root.tag}"
    if r < 0.6:
        for child in list(root):
            root.remove(child)
        return "empty robot"
    inertia = [e for e in root.iter() if e.tag == "inertia"]
    if not inertia:
        return "skip: no inertia"
    el = rng.choice(inertia)
    el.attrib.update(ixx="1", iyy="1", izz="3", ixy="0", ixz="0", iyz="0")
    return "inertia violating the triangle inequality"


XML_MUTATIONS = (x_delete_element, x_delete_attribute, x_attribute, x_attribute, x_joint_type,
                 x_joint_type, x_mimic, x_duplicate, x_cycle, x_rename_link, x_chain, x_foreign,
                 x_root)

ENTITIES = (
    '<!DOCTYPE robot [<!ENTITY x SYSTEM "file:///etc/passwd">]>',
    '<!DOCTYPE robot [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">'
    '<!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;"><!ENTITY d "&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;">'
    '<!ENTITY e "&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;"><!ENTITY f "&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;">]>',
    '<!DOCTYPE robot [<!ENTITY n "tip">]>',
    '<!DOCTYPE robot SYSTEM "http://127.0.0.1:9/robot.dtd">',
)


def b_truncate(data: bytes, rng: random.Random) -> tuple[bytes, str]:
    return t_truncate(data, rng)


def b_insert(data: bytes, rng: random.Random) -> tuple[bytes, str]:
    if rng.random() < 0.5:
        return t_bytes(data, rng)
    n = rng.randrange(len(data))
    junk = rng.choice((b"\x00", b"<", b"&", b"&nope;", b"]]>", b"<![CDATA[", b"<?pi x?>",
                       b"<!--", b"\xef\xbb\xbf", b"\xff\xfe", b"&#0;", b"&#x110000;"))
    return data[:n] + junk + data[n:], f"insert {junk!r} at byte {n}"


def b_encoding(data: bytes, rng: random.Random) -> tuple[bytes, str]:
    text = data.decode("utf-8", "replace").replace("<robot", "<!-- caf\u00e9 --><robot", 1)
    declared = rng.choice(("latin-1", "utf-16", "utf-8", "ascii", "cp500", "utf-32", "bogus-enc",
                           "UTF-16LE", "x" * 100, "utf-7"))
    actual = rng.choice(("utf-8", "latin-1", "utf-16", "utf-32", "cp500", declared))
    prolog = f'<?xml version="1.0" encoding="{declared}"?>\n' if rng.random() < 0.8 else ""
    try:
        out = (prolog + text).encode(actual)
    except (LookupError, UnicodeError):
        out = (prolog + text).encode("utf-8")
        actual = "utf-8"
    if rng.random() < 0.2:
        out = codecs.BOM_UTF8 + out
    return out, f"declared {shown(declared)}, written as {actual}"


def b_doctype(data: bytes, rng: random.Random) -> tuple[bytes, str]:
    decl = rng.choice(ENTITIES)
    text = data.decode("utf-8", "replace")
    use = rng.choice(("&x;", "&f;", "&n;", ""))
    text = text.replace('name="two_link"', f'name="{use}"').replace('name="ur5"', f'name="{use}"')
    return (decl + "\n" + text).encode(), f"doctype {shown(decl)} using {use!r}"


BYTE_MUTATIONS = (b_truncate, b_insert, b_insert, b_encoding, b_encoding, b_doctype)


def urdf_case(case: str, text: str) -> tuple[bytes, list[str]]:
    """The fuzzed URDF bytes of ``case`` and what was done."""
    rng = random.Random(case)
    steps = []
    mode = rng.random()
    if mode < 0.8:
        root = ET.fromstring(text)
        for _ in range(rng.choice((1, 1, 2, 3))):
            steps.append(rng.choice(XML_MUTATIONS)(root, rng))
        data = ET.tostring(root, encoding="unicode").encode()
    else:
        data = text.encode()
    if mode >= 0.6:
        for _ in range(rng.choice((1, 1, 2))):
            data, step = rng.choice(BYTE_MUTATIONS)(data, rng)
            steps.append(step)
    return data, steps
