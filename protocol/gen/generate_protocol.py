#!/usr/bin/python3
"""Generate protocol/include/auv/protocol/messages.hpp from protocol/auv.dbc.

Usage: generate_protocol.py DBC_FILE OUTPUT_HPP [--check]

protocol/auv.dbc is the single source of the wire protocol. This script reads it with canmatrix and
writes the C++ per-message layer: MessageKind, NodeId, the enums of enumerated signals (VAL_), the
typed message structs, the signal tables, kMessages, the value-name tables, MessageTraits (which
field travels in which signal, by the signal's DBC attributes) and to_string. The codec itself
(protocol/include/auv/protocol/codec.hpp) is hand-written and generic over these tables.

The C++ side is named by DBC attributes (docs/protocol.md, "Adding a message or a signal"):
  BO_ CppStruct         struct name; MessageKind enumerator is k<CppStruct>
  BO_ CppTable          name of the signal table (default k<CppStruct>); IDs sharing a table must
                        have identical signals
  BO_ CppInstance       instance number of a kind with several IDs (setpoint group, thruster, node)
  BO_ CppInstanceField  the struct field that holds that instance number
  SG_ CppField          struct field the signal carries: `name`, or `name[i]` for an array element;
                        several signals naming one scalar field carry parts of it (modulo wrap)
  SG_ CppType           bool, double, uint8_t..uint64_t, or an enum type generated from the
                        signal's VAL_ names (k + CamelCase of each value name)
  SG_ CppWrap           saturate (default: the codec clamps), modulo (unsigned field taken modulo
                        factor * 2^length, minus the part below factor), angle (wrapped to [0, 2 pi))
  SG_ GenSigStartValue  raw value of the struct field's default (else 0)
  SG_ CppBits           an unsigned mask signal whose bit i is the value i of the named enum type
                        (an enum generated from another signal's VAL_ names): the generator emits
                        bit(value) for the enum and lists the signal in kBitTables

--check: do not write; exit 1 (with a diff) when OUTPUT_HPP differs from what would be generated.
The output is piped through clang-format (the repository's .clang-format), so it passes the format
check as generated.
"""
import difflib
import os
import re
import subprocess
import sys
from collections import OrderedDict
from decimal import Decimal

import canmatrix.formats

INT_TYPES = {"uint8_t": 8, "uint16_t": 16, "uint32_t": 32, "uint64_t": 64}
HEADER_SIGNALS = [("crc", 0, 8), ("counter", 8, 4)]
MAX_SIGNALS = 8


class DbcError(Exception):
    pass


def camel(name):
    return "".join(part[:1].upper() + part[1:] for part in name.split("_"))


def cpp_string(s):
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def cpp_double(d):
    s = format(Decimal(d), "f")
    if "." not in s:
        s += ".0"
    return s


def attr(obj, name, defines):
    """An attribute's value, or its BA_DEF_DEF_ default."""
    if name in obj.attributes:
        value = obj.attributes[name]
    elif name in defines:
        value = defines[name].defaultValue
    else:
        value = None
    if isinstance(value, str):
        value = value.strip('"')
    return value


class Field:
    def __init__(self, name, cpp_type):
        self.name = name
        self.cpp_type = cpp_type
        self.array_len = 0  # 0: scalar
        self.is_array = None
        self.docs = []
        self.default_raw = None


def parse_field(text):
    m = re.fullmatch(r"([a-z][a-z0-9_]*)(?:\[(\d+)\])?", text)
    if not m:
        raise DbcError(f"CppField {text!r}: expected name or name[index]")
    return m.group(1), (int(m.group(2)) if m.group(2) is not None else None)


def stem_matches(signal, field):
    """A field carries a signal of its own name: a leading part of the field's name ("_"
    separated) starts the signal's name or the other way round (u -> u_m_s, thrust_3 ->
    thrust_n[0], trajectory -> trajectory_id, faults -> fault_flags). Catches swapped CppField
    attributes such as u <-> v."""
    a = signal.rstrip("s")
    parts = field.split("_")
    prefixes = ["_".join(parts[:k]) for k in range(1, len(parts) + 1)]
    return any(a.startswith(p) or p.startswith(a) for p in prefixes)


class Model:
    def __init__(self, db):
        self.db = db
        self.version = int(attr(db, "ProtocolVersion", db.global_defines))
        self.nodes = [bu.name for bu in db.ecus]
        self.frames = sorted(db.frames, key=lambda f: f.arbitration_id.id)
        self.kinds = OrderedDict()  # struct -> dict
        self.tables = OrderedDict()  # table name -> signal list
        self.enums = OrderedDict()  # type -> [(raw, name)]
        self.value_tables = OrderedDict()  # table name -> [(raw, name)]
        self.value_refs = []  # (struct, signal, table name), deduplicated
        self.bit_refs = []  # (struct, signal, enum type, signal length, where), deduplicated
        self.messages = []
        self._build()

    def _build(self):
        for f in self.frames:
            self._add_frame(f)
        self._check_bits_and_instances()

    def _add_frame(self, f):
        """Checks one BO_ (11-bit ID, DLC 8, CppStruct, DataId, the crc/counter header) and adds
        its message, its kind's frame and fields, and its signal table."""
        fd = self.db.frame_defines
        where = f"BO_ {f.arbitration_id.id} {f.name}"
        if f.arbitration_id.extended or f.size != 8:
            raise DbcError(f"{where}: the protocol uses 11-bit IDs and DLC 8")
        struct = attr(f, "CppStruct", fd)
        if not struct:
            raise DbcError(f"{where}: no CppStruct attribute")
        table = attr(f, "CppTable", fd) or "k" + struct
        instance = int(attr(f, "CppInstance", fd) or 0)
        inst_field = attr(f, "CppInstanceField", fd) or ""
        data_id = int(attr(f, "DataId", fd) or -1)
        if data_id != (self.version << 11 | f.arbitration_id.id):
            raise DbcError(f"{where}: DataId {data_id} is not ProtocolVersion << 11 | ID")
        header = [(s.name, s.start_bit, s.size) for s in f.signals[:2]]
        if header != HEADER_SIGNALS:
            raise DbcError(f"{where}: the first signals must be crc 0|8 and counter 8|4")
        payload = f.signals[2:]
        if len(payload) > MAX_SIGNALS:
            raise DbcError(f"{where}: more than {MAX_SIGNALS} payload signals")
        kind = self.kinds.setdefault(
            struct, {"frames": [], "fields": OrderedDict(), "inst_field": inst_field})
        if kind["inst_field"] != inst_field:
            raise DbcError(f"{where}: CppInstanceField differs between IDs of {struct}")
        if any(m["instance"] == instance for m in kind["frames"]):
            raise DbcError(f"{where}: instance {instance} of {struct} twice")
        if struct == "Heartbeat" and self.nodes.index(f.transmitters[0]) != instance:
            raise DbcError(f"{where}: heartbeat instance must be the sender's node id")
        mapping = [self._add_signal(where, struct, kind, i, s) for i, s in enumerate(payload)]
        layout = [(s.name, s.start_bit, s.size, bool(s.is_signed), s.factor, s.offset, s.min,
                   s.max, s.unit or "", (s.comment or "").strip()) for s in payload]
        if self.tables.setdefault(table, layout) != layout:
            raise DbcError(f"{where}: table {table} differs between the IDs that share it")
        msg = {"frame": f, "struct": struct, "table": table, "instance": instance,
               "mapping": mapping, "cycle": int(attr(f, "GenMsgCycleTime", fd) or 0),
               "sender": ",".join(f.transmitters), "comment": (f.comment or "").strip()}
        kind["frames"].append(msg)
        self.messages.append(msg)

    def _add_signal(self, where, struct, kind, i, s):
        """Checks one payload signal (byte order, CppField/CppType, its names and encoding) and
        adds it to its field; returns its mapping (index, field, array index, type, wrap, signal)."""
        sd = self.db.signal_defines
        swhere = f"{where}.{s.name}"
        if not s.is_little_endian:
            raise DbcError(f"{swhere}: Motorola byte order")
        field_text = attr(s, "CppField", sd)
        cpp_type = attr(s, "CppType", sd)
        wrap = attr(s, "CppWrap", sd) or "saturate"
        if not field_text or not cpp_type:
            raise DbcError(f"{swhere}: CppField and CppType are required")
        fname, index = parse_field(field_text)
        if not stem_matches(s.name, fname):
            raise DbcError(f"{swhere}: field {fname} does not carry signal {s.name}")
        values = self._add_value_names(swhere, struct, s, cpp_type)
        self._check_encoding(swhere, struct, s, cpp_type, values, wrap)
        self._add_to_field(swhere, kind, s, fname, index, cpp_type)
        return (i, fname, index, cpp_type, wrap, s)

    def _add_value_names(self, swhere, struct, s, cpp_type):
        """The signal's VAL_ names (sorted (raw, name)), recorded as its enum type's values and as
        a value table; an enum type needs them and must have the same ones everywhere."""
        values = sorted((int(k), str(v)) for k, v in (s.values or {}).items())
        if cpp_type not in INT_TYPES and cpp_type not in ("bool", "double"):
            if not values:
                raise DbcError(f"{swhere}: enum type {cpp_type} needs VAL_ names")
            if self.enums.setdefault(cpp_type, values) != values:
                raise DbcError(f"{swhere}: VAL_ of {cpp_type} differ between signals")
        if values:
            vt = f"k{cpp_type}Names" if cpp_type in self.enums else f"k{camel(s.name)}Names"
            if self.value_tables.setdefault(vt, values) != values:
                raise DbcError(f"{swhere}: value table {vt} differs between signals")
            if (struct, s.name, vt) not in self.value_refs:
                self.value_refs.append((struct, s.name, vt))
        return values

    def _check_encoding(self, swhere, struct, s, cpp_type, values, wrap):
        """CppBits (recorded for the bit constants), CppWrap modulo and angle: each only on the
        field types and scalings it is defined for."""
        bits = attr(s, "CppBits", self.db.signal_defines)
        if bits:
            if cpp_type not in INT_TYPES or values or s.offset != 0 or s.factor != 1:
                raise DbcError(f"{swhere}: CppBits needs an unsigned integer field "
                               "of factor 1 without VAL_ names")
            if not any(r[:2] == (struct, s.name) for r in self.bit_refs):
                self.bit_refs.append((struct, s.name, bits, s.size, swhere))
        if wrap == "modulo":
            if cpp_type not in INT_TYPES or s.offset != 0 or s.factor != int(s.factor):
                raise DbcError(f"{swhere}: modulo needs an unsigned field, integer factor")
            if int(s.factor) << s.size > 1 << 63:
                raise DbcError(f"{swhere}: modulo range exceeds 2^63")
        if wrap == "angle" and (cpp_type != "double" or s.min != 0):
            raise DbcError(f"{swhere}: angle needs a double field and min 0")

    def _add_to_field(self, swhere, kind, s, fname, index, cpp_type):
        """The struct field the signal fills (created on first use): one type, scalar or array
        throughout, its length, doc lines and default raw value (GenSigStartValue)."""
        field = kind["fields"].get(fname)
        if field is None:
            field = kind["fields"][fname] = Field(fname, cpp_type)
        if field.cpp_type != cpp_type:
            raise DbcError(f"{swhere}: field {fname} has two types")
        if field.is_array is None:
            field.is_array = index is not None
        if field.is_array != (index is not None):
            raise DbcError(f"{swhere}: field {fname} is both scalar and array")
        if index is not None:
            field.array_len = max(field.array_len, index + 1)
        comment = (s.comment or "").strip()
        doc = (f"[{index}] " if index is not None else "") + s.name
        doc += f" ({s.unit})" if s.unit else ""
        doc += f": {comment}" if comment else ""
        if doc not in field.docs and (index is not None or not kind["frames"]):
            field.docs.append(doc)
        start = attr(s, "GenSigStartValue", self.db.signal_defines)
        if start is not None and int(start) != 0:
            field.default_raw = int(start)

    def _check_bits_and_instances(self):
        """Every CppBits names an enum type naming each of its bits; a struct on several IDs has
        CppInstance and CppInstanceField."""
        for struct, sname, bits, length, swhere in self.bit_refs:
            if bits not in self.enums:
                raise DbcError(f"{swhere}: CppBits {bits} is no enum type of a signal")
            named = {raw for raw, _ in self.enums[bits]}
            if any(i not in named for i in range(length)):
                raise DbcError(f"{swhere}: CppBits {bits} does not name each of its {length} bits")
        for struct, kind in self.kinds.items():
            if len(kind["frames"]) > 1 and not kind["inst_field"]:
                raise DbcError(f"{struct}: several IDs need CppInstance and CppInstanceField")


# ---------------------------------------------------------------------------------------------
# C++ emission
# ---------------------------------------------------------------------------------------------


def type_name(cpp_type):
    return "std::" + cpp_type if cpp_type in INT_TYPES else cpp_type


def to_value_expr(fname, index, cpp_type, wrap, s):
    ref = f"m.{fname}" + (f"[{index}]" if index is not None else "")
    if cpp_type == "bool":
        return f"{ref} ? 1.0 : 0.0"
    if cpp_type == "double":
        if wrap == "angle":
            limit = cpp_double(Decimal(s.max) + Decimal(s.factor) / 2)
            return f"detail::wrap_angle_0_2pi({ref}, {limit})"
        return ref
    if wrap == "modulo":
        return (f"static_cast<double>(detail::modulo_part({ref}, {int(s.factor)}U, "
                f"{s.size}U))")
    return f"static_cast<double>({ref})"


def from_value_expr(cpp_type, i):
    if cpp_type == "bool":
        return f"v[{i}] != 0.0"
    if cpp_type == "double":
        return f"v[{i}]"
    if cpp_type in INT_TYPES:
        return f"detail::to_uint<std::{cpp_type}>(v[{i}])"
    return f"static_cast<{cpp_type}>(detail::to_uint<std::uint8_t>(v[{i}]))"


def encode_body(msg):
    return [f"v[{i}] = {to_value_expr(fname, index, t, w, s)};"
            for i, fname, index, t, w, s in msg["mapping"]]


def decode_body(msg):
    parts = OrderedDict()
    for i, fname, index, t, w, s in msg["mapping"]:
        target = fname + (f"[{index}]" if index is not None else "")
        parts.setdefault((target, t), []).append(i)
    lines = []
    for (target, t), idx in parts.items():
        if len(idx) == 1:
            lines.append(f"m.{target} = {from_value_expr(t, idx[0])};")
        else:
            terms = " + ".join(from_value_expr(t, i) for i in idx)
            lines.append(f"m.{target} = static_cast<{type_name(t)}>({terms});")
    return lines


def per_instance(kind, body, selector):
    """One body when every ID maps alike, else a switch on the instance."""
    bodies = [body(m) for m in kind["frames"]]
    if all(b == bodies[0] for b in bodies):
        return bodies[0]
    out = [f"switch ({selector}) {{"]
    frames = kind["frames"]
    for k, (m, b) in enumerate(zip(frames, bodies)):
        out.append(f"case {m['instance']}:")
        if k + 1 == len(frames) or bodies[k + 1] != b:  # IDs that map alike share one body
            out += b + ["break;"]
    out += ["default:", "break;", "}"]
    return out


def enum_value(name):
    return "k" + camel(name)


def emit(model, dbc_name):
    """The whole generated header's text."""
    o = emit_preamble(dbc_name)
    w = o.append
    for section in (emit_kinds_and_enums, emit_structs, emit_tables, emit_to_string, emit_traits):
        section(w, model)
    w("}  // namespace auv::proto")
    return "\n".join(o) + "\n"


def emit_preamble(dbc_name):
    """The file comment, the includes and the opening namespace, as a list of lines."""
    o = []
    w = o.append
    w(f"// GENERATED by protocol/gen/generate_protocol.py from {dbc_name}: do not edit; edit the DBC")
    w("// and regenerate (docs/protocol.md, \"Adding a message or a signal\"). The ctest")
    w("// protocol_generated_is_current fails when this file is stale.")
    w("//")
    w("// The per-message layer of the wire protocol: message kinds, node ids, the enums of")
    w("// enumerated signals, typed messages, signal and value tables, and MessageTraits (which")
    w("// struct field travels in which signal). The generic codec is auv/protocol/codec.hpp.")
    w("// Everything here is constexpr, allocation-free and exception-free.")
    w("#pragma once")
    w("")
    w("#include <array>")
    w("#include <cstddef>")
    w("#include <cstdint>")
    w("#include <string_view>")
    w("#include <variant>")
    w("")
    w('#include "auv/protocol/spec.hpp"')
    w("")
    w("namespace auv::proto {")
    w("")
    return o


def emit_kinds_and_enums(w, model):
    """kProtocolVersion, MessageKind, NodeId and the enums of enumerated signals."""
    w(f"inline constexpr std::uint8_t kProtocolVersion = {model.version};")
    w("")
    w("enum class MessageKind : std::uint8_t {")
    for k, struct in enumerate(model.kinds):
        w(f"  k{struct} = {k},")
    w("  kCount,")
    w("};")
    w("")
    w("/// Node names and ids (DBC BU_ order; heartbeat instance = node id).")
    w("enum class NodeId : std::uint8_t {")
    for k, node in enumerate(model.nodes):
        w(f"  k{camel(node)} = {k},")
    w("};")
    w(f"inline constexpr std::uint8_t kNodeCount = {len(model.nodes)};")
    w("")
    for etype, values in model.enums.items():
        w(f"/// DBC VAL_ names of the signals of type {etype}.")
        w(f"enum class {etype} : std::uint8_t {{")
        for raw, name in values:
            w(f"  {enum_value(name)} = {raw},")
        w("};")
        w(f"inline constexpr std::size_t k{etype}Count = {len(values)};")
        if any(r[2] == etype for r in model.bit_refs):
            w(f"/// The bit of a {etype} in a mask signal (CppBits {etype}): bit i is value i.")
            w(f"constexpr std::uint8_t bit({etype} value) {{")
            w("  return static_cast<std::uint8_t>(1U << static_cast<unsigned>(value));")
            w("}")
        w("")


def emit_structs(w, model):
    """One typed message struct per kind, and AnyMessage."""
    w("// ---------------------------------------------------------------------------------------")
    w("// Typed messages. Field units are in the names; ranges are those of the signal tables.")
    w("// ---------------------------------------------------------------------------------------")
    w("")
    for struct, kind in model.kinds.items():
        frames = kind["frames"]
        if len(frames) == 1:
            doc = frames[0]["comment"]
            w(f"/// {frames[0]['frame'].name} (0x{frames[0]['frame'].arbitration_id.id:03X}): {doc}")
        else:
            ids = ", ".join(f"{m['instance']}: 0x{m['frame'].arbitration_id.id:03X}"
                            for m in frames)
            w(f"/// {struct}, one CAN ID per {kind['inst_field']} ({ids}).")
        w(f"struct {struct} {{")
        if kind["inst_field"]:
            w("  /// selects the CAN ID: " + ", ".join(
                f"{m['instance']} {m['frame'].name}" for m in frames))
            w(f"  std::uint8_t {kind['inst_field']} = 0;")
        for fname, field in kind["fields"].items():
            for d in field.docs:
                w(f"  /// {d}")
            t = type_name(field.cpp_type)
            if field.array_len:
                w(f"  std::array<{t}, {field.array_len}> {fname}{{}};")
            elif field.cpp_type == "bool":
                w(f"  bool {fname} = false;")
            elif field.cpp_type == "double":
                w(f"  double {fname} = 0.0;")
            elif field.cpp_type in INT_TYPES:
                w(f"  {t} {fname} = 0;")
            else:
                values = dict(model.enums[field.cpp_type])
                raw = field.default_raw if field.default_raw is not None else min(values)
                if raw not in values:
                    raise DbcError(f"{struct}.{fname}: GenSigStartValue {raw} has no VAL_ name")
                w(f"  {t} {fname} = {t}::{enum_value(values[raw])};")
        w(f"  friend constexpr bool operator==(const {struct}&, const {struct}&) = default;")
        w("};")
        w("")
    w("using AnyMessage = std::variant<std::monostate, " + ", ".join(model.kinds) + ">;")
    w("")


def emit_tables(w, model):
    """The header's signals, the signal tables with their indices, kMessages, the value tables."""
    w("// ---------------------------------------------------------------------------------------")
    w("// Tables")
    w("// ---------------------------------------------------------------------------------------")
    w("")
    w("/// The E2E header every message starts with (listed in the DBC in every message).")
    first = model.frames[0]
    w("inline constexpr std::array<SignalSpec, 2> kHeaderSignals{{")
    for s in first.signals[:2]:
        spec = signal_spec(s.name, s.start_bit, s.size, bool(s.is_signed), s.factor, s.offset,
                           s.min, s.max, s.unit or "", (s.comment or "").strip())
        w(f"    {spec},")
    w("}};")
    w("")
    w("namespace tables {")
    for table, layout in model.tables.items():
        w(f"inline constexpr std::array<SignalSpec, {len(layout)}> {table}{{{{")
        for row in layout:
            w(f"    {signal_spec(*row)},")
        w("}};")
        emit_signal_indices(w, table, layout)
    w("}  // namespace tables")
    w("")
    w("/// Every message of the protocol, in priority order (lowest ID = highest priority).")
    w(f"inline constexpr std::array<MessageSpec, {len(model.messages)}> kMessages{{{{")
    for m in model.messages:
        f = m["frame"]
        w(f"    {{{cpp_string(f.name)}, MessageKind::k{m['struct']}, "
          f"0x{f.arbitration_id.id:03X}, {m['instance']}, {m['cycle']}, {cpp_string(m['sender'])},"
          f" tables::{m['table']}, {cpp_string(m['comment'])}}},")
    w("}};")
    w("")
    w("namespace tables {")
    for vt, values in model.value_tables.items():
        w(f"inline constexpr std::array<ValueName, {len(values)}> {vt}{{{{")
        for raw, name in values:
            w(f"    {{{raw}, {cpp_string(name)}}},")
        w("}};")
    w("}  // namespace tables")
    w("")
    w("/// The value names (DBC VAL_) of every enumerated signal, per message kind.")
    w(f"inline constexpr std::array<ValueTable, {len(model.value_refs)}> kValueTables{{{{")
    for struct, sname, vt in model.value_refs:
        w(f"    {{MessageKind::k{struct}, {cpp_string(sname)}, tables::{vt}}},")
    w("}};")
    w("")
    w("/// The bit names of every mask signal (DBC CppBits): `raw` is the bit index.")
    w(f"inline constexpr std::array<ValueTable, {len(model.bit_refs)}> kBitTables{{{{")
    for struct, sname, bits, _, _ in model.bit_refs:
        w(f"    {{MessageKind::k{struct}, {cpp_string(sname)}, tables::k{bits}Names}},")
    w("}};")
    w("")


def emit_to_string(w, model):
    """to_string of MessageKind and of every enum."""
    w("constexpr std::string_view to_string(MessageKind kind) {")
    w("  switch (kind) {")
    for struct in model.kinds:
        w(f"    case MessageKind::k{struct}:")
        w(f"      return {cpp_string(struct)};")
    w("    case MessageKind::kCount:")
    w("      break;")
    w("  }")
    w('  return "invalid";')
    w("}")
    w("")
    for etype, values in model.enums.items():
        w(f"/// The DBC VAL_ name of a {etype}, or \"invalid\".")
        w(f"constexpr std::string_view to_string({etype} value) {{")
        w("  switch (value) {")
        for raw, name in values:
            w(f"    case {etype}::{enum_value(name)}:")
            w(f"      return {cpp_string(name)};")
        w("  }")
        w('  return "invalid";')
        w("}")
        w("")


def emit_traits(w, model):
    """MessageTraits<M> per kind and make_message."""
    w("// ---------------------------------------------------------------------------------------")
    w("// MessageTraits<M>: kind, instance, and which field travels in which signal (the DBC's")
    w("// CppField attributes). to_values fills the physical values in table order; from_values")
    w("// builds the message from decoded values.")
    w("// ---------------------------------------------------------------------------------------")
    w("")
    w("template <typename M>")
    w("struct MessageTraits;")
    w("")
    for struct, kind in model.kinds.items():
        inst = kind["inst_field"]
        w("template <>")
        w(f"struct MessageTraits<{struct}> {{")
        w(f"  static constexpr MessageKind kKind = MessageKind::k{struct};")
        if inst:
            w(f"  static constexpr std::uint8_t instance(const {struct}& m) {{ return m.{inst}; }}")
        else:
            w(f"  static constexpr std::uint8_t instance(const {struct}&) {{ return 0; }}")
        w(f"  static constexpr void to_values(const {struct}& m, SignalValues& v) {{")
        for line in per_instance(kind, encode_body, f"m.{inst}"):
            w("    " + line)
        w("  }")
        param = "instance" if inst else ""
        w(f"  static constexpr {struct} from_values(const SignalValues& v, std::uint8_t {param}) {{")
        w(f"    {struct} m{{}};")
        if inst:
            w(f"    m.{inst} = instance;")
        for line in per_instance(kind, decode_body, "instance"):
            w("    " + line)
        w("    return m;")
        w("  }")
        w("};")
    w("")
    w("/// The typed message of a spec's kind, built from decoded values.")
    w("constexpr AnyMessage make_message(const MessageSpec& spec, const SignalValues& v) {")
    w("  switch (spec.kind) {")
    for struct in model.kinds:
        w(f"    case MessageKind::k{struct}:")
        w(f"      return MessageTraits<{struct}>::from_values(v, spec.instance);")
    w("    case MessageKind::kCount:")
    w("      break;")
    w("  }")
    w("  return std::monostate{};")
    w("}")
    w("")


def emit_signal_indices(w, table, layout):
    """The index of each signal of `table` by name (tables::kDvlVelocity[DvlVelocitySignal::kU])."""
    w(f"/// The index of each signal in {table}, by name.")
    w(f"struct {table[1:]}Signal {{")
    for i, row in enumerate(layout):
        w(f"  static constexpr std::size_t k{camel(row[0])} = {i};")
    w("};")


def signal_spec(name, start, length, signed, factor, offset, lo, hi, unit, comment):
    return (f"{{{cpp_string(name)}, {start}, {length}, {'true' if signed else 'false'}, "
            f"{cpp_double(factor)}, {cpp_double(offset)}, {cpp_double(lo)}, {cpp_double(hi)}, "
            f"{cpp_string(unit)}, {cpp_string(comment)}}}")


def clang_format(text, out_path):
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    style = os.path.join(root, ".clang-format")
    try:
        return subprocess.run(["clang-format", f"--style=file:{style}",
                               f"--assume-filename={out_path}"], input=text, text=True,
                              capture_output=True, check=True).stdout
    except FileNotFoundError as e:
        raise DbcError("clang-format not found (toolchain/setup-host.sh installs it)") from e


def main(argv):
    args = [a for a in argv[1:] if not a.startswith("--")]
    check = "--check" in argv[1:]
    if len(args) != 2:
        print(__doc__)
        return 2
    dbc_path, out_path = args
    try:
        model = Model(canmatrix.formats.loadp_flat(dbc_path))
        text = clang_format(emit(model, "protocol/" + os.path.basename(dbc_path)), out_path)
    except DbcError as e:
        print(f"{dbc_path}: {e}", file=sys.stderr)
        return 1
    if check:
        try:
            with open(out_path, encoding="utf-8") as f:
                current = f.read()
        except FileNotFoundError:
            current = ""
        if current != text:
            sys.stdout.writelines(difflib.unified_diff(
                current.splitlines(True), text.splitlines(True), out_path, "generated"))
            print(f"{out_path} is stale: run protocol/gen/generate_protocol.py {dbc_path} {out_path}")
            return 1
        print(f"{out_path} is current ({len(model.messages)} messages)")
        return 0
    with open(out_path, "w", encoding="utf-8") as f:
        f.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
