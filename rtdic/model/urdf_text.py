"""Reading URDF text: size limit, byte-order marks, the declared encoding, UTF-8 otherwise.

Python's XML parser honours an encoding declared in the prolog, Pinocchio's (tinyxml2) assumes
UTF-8; :func:`decode_urdf` decodes once, the way the XML standard says, and hands both parsers
the same text.
"""

from __future__ import annotations

import codecs
import os
import re
import xml.etree.ElementTree as ET

from rtdic.errors import UrdfError, shown

MAX_URDF_BYTES = 16 * 2**20
"""Largest URDF file rtdic reads [bytes] (real robots' URDFs are well below 1 MB)."""

_BOMS = (
    (codecs.BOM_UTF32_LE, "utf-32"), (codecs.BOM_UTF32_BE, "utf-32"),
    (codecs.BOM_UTF8, "utf-8-sig"), (codecs.BOM_UTF16_LE, "utf-16"),
    (codecs.BOM_UTF16_BE, "utf-16"),
)
_DECLARED_ENCODING = re.compile(rb"\s*<\?xml[^>]*?\sencoding\s*=\s*[\"']([A-Za-z][\w.-]*)[\"']")
_DECLARATION = re.compile(r"\A\s*<\?xml[^>]*\?>")


def read_urdf(path: str | os.PathLike[str]) -> str:
    """Read a URDF file as text, honouring its declared encoding, within the size limit.

    Raises:
        UrdfError: the file is missing, not a regular file, unreadable, larger than
            :data:`MAX_URDF_BYTES`, or does not decode (see :func:`decode_urdf`).
    """
    path_str = os.fspath(path)
    if not os.path.exists(path_str):
        raise UrdfError(path_str, "file not found")
    if not os.path.isfile(path_str):
        raise UrdfError(path_str, "not a regular file (a directory?); expected a .urdf file")
    try:
        size = os.path.getsize(path_str)
        if size > MAX_URDF_BYTES:
            raise UrdfError(path_str, too_large(size))
        with open(path_str, "rb") as f:
            data = f.read(MAX_URDF_BYTES + 1)
    except OSError as e:
        raise UrdfError(path_str, f"cannot read the file: {e.strerror or e}") from e
    return decode_urdf(data, path_str)


def decode_urdf(data: bytes, path_for_messages: str = "<string>") -> str:
    """Decode URDF bytes: a byte-order mark, else the XML declaration's encoding, else UTF-8.

    The returned text has no XML declaration (it described the bytes, not the text), so that
    Python's and Pinocchio's parsers read the same characters.

    Raises:
        UrdfError: more than :data:`MAX_URDF_BYTES` bytes, an encoding Python does not know, or
            bytes that are not valid in the encoding (with their offset and line).
    """
    if len(data) > MAX_URDF_BYTES:
        raise UrdfError(path_for_messages, too_large(len(data)))
    encoding, declared = "utf-8", False
    for bom, name in _BOMS:
        if data.startswith(bom):
            encoding = name
            break
    else:
        if data.startswith(b"<\0"):
            encoding = "utf-16-le"
        elif data.startswith(b"\0<"):
            encoding = "utf-16-be"
        else:
            match = _DECLARED_ENCODING.match(data)
            if match:
                encoding, declared = match.group(1).decode("ascii"), True
    try:
        codecs.lookup(encoding)
    except LookupError:
        raise UrdfError(
            path_for_messages, f"the XML declaration names encoding {shown(encoding)}, which "
            "Python does not know (use UTF-8)"
        ) from None
    try:
        text = data.decode(encoding)
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        source = f"declared encoding {encoding!r}" if declared else encoding.upper()
        raise UrdfError(
            path_for_messages,
            f"is not valid {source}: byte 0x{data[e.start]:02x} at offset {e.start} (line "
            f"{line}); save the file as UTF-8 or declare its encoding in <?xml ... encoding=?>",
        ) from None
    return _DECLARATION.sub("", text.lstrip("\ufeff"), count=1)


def too_large(size: int) -> str:
    """The message for a URDF of ``size`` bytes (or characters) over the limit."""
    return (f"is {size / 2**20:.1f} MiB; rtdic reads URDFs up to {MAX_URDF_BYTES // 2**20} MiB "
            "(meshes belong in separate files)")


def parse_urdf_xml(xml: str | bytes, path_for_messages: str = "<string>") -> ET.Element:
    """Parse URDF text into an ElementTree root, keeping comments, and check the root tag.

    Args:
        xml: the URDF document.
        path_for_messages: the name error messages give the document.

    Returns:
        The ``<robot>`` element.

    Raises:
        UrdfError: the XML is malformed (with the parser's reason and line) or its root element
            is not ``<robot>``.
    """
    parser = ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))
    try:
        root = ET.fromstring(xml, parser=parser)
    except ET.ParseError as e:
        line, column = e.position
        reason = str(e).split(":", 1)[0]
        raise UrdfError(
            path_for_messages, f"malformed XML at line {line}, column {column + 1}: {reason}"
        ) from e
    if local_tag(root.tag) != "robot":
        raise UrdfError(
            path_for_messages,
            f"root element is <{local_tag(root.tag)}>, expected <robot> (is this a URDF? "
            "xacro files must be expanded first)",
        )
    return root


def local_tag(tag: object) -> str:
    """Return an element tag without its ``{namespace}``; comments have non-string tags."""
    return tag.rsplit("}", 1)[-1] if isinstance(tag, str) else ""
