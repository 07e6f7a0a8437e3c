"""Readers for the three library formats Skinlab ships (ELF, PE, Mach-O), in plain python3 with no tools.

They read what the platform checks of test_dist.py need, straight from the bytes, so the checks hold the same on
any machine: a shared library's CPU, the symbols it exports, what it imports (glibc symbol versions, DLLs), the
minimum macOS version, and whether a Mach-O file's ad-hoc code signature is valid (each page's SHA-256 against
the code directory).
"""
import hashlib
import struct


class FormatError(Exception):
    pass


def _cstr(data, off):
    end = data.find(b"\0", off)
    if end < 0:
        raise FormatError("unterminated string at %d" % off)
    return data[off:end].decode("ascii", "replace")


# ---- ELF (64-bit, little-endian) ----------------------------------------------------------------------------------
ELF_MACHINES = {62: "x86_64", 183: "aarch64"}


def read_elf(data):
    """{'machine', 'type', 'needed', 'exports', 'versions'}: exports are the defined global dynamic symbols;
    versions the symbol versions the file needs, per library ({'libc.so.6': {'GLIBC_2.17', ...}})."""
    if data[:4] != b"\x7fELF" or data[4] != 2 or data[5] != 1:
        raise FormatError("not a 64-bit little-endian ELF file")
    (e_type, e_machine, _, _, _, e_shoff, _, _, _, _, e_shentsize, e_shnum, _) = struct.unpack_from(
        "<HHIQQQIHHHHHH", data, 16)
    sections = []
    for i in range(e_shnum):
        name, sh_type, _, _, off, size, link, info, _, entsize = struct.unpack_from(
            "<IIQQQQIIQQ", data, e_shoff + i * e_shentsize)
        sections.append({"type": sh_type, "off": off, "size": size, "link": link, "info": info, "entsize": entsize})
    by_type = {}
    for s in sections:
        by_type.setdefault(s["type"], s)
    SHT_DYNSYM, SHT_DYNAMIC, SHT_GNU_VERNEED = 11, 6, 0x6ffffffe
    dynsym = by_type.get(SHT_DYNSYM)
    if dynsym is None:
        raise FormatError("no dynamic symbol table")
    strtab = sections[dynsym["link"]]["off"]
    exports = set()
    for i in range(dynsym["size"] // 24):
        st_name, st_info, st_other, st_shndx, _, _ = struct.unpack_from("<IBBHQQ", data, dynsym["off"] + 24 * i)
        bind, visibility = st_info >> 4, st_other & 3
        if st_shndx != 0 and bind in (1, 2) and visibility == 0 and st_name:  # GLOBAL/WEAK, DEFAULT, defined
            exports.add(_cstr(data, strtab + st_name))
    needed = []
    dyn = by_type.get(SHT_DYNAMIC)
    if dyn is not None:
        dstr = sections[dyn["link"]]["off"]
        for i in range(dyn["size"] // 16):
            tag, val = struct.unpack_from("<qQ", data, dyn["off"] + 16 * i)
            if tag == 0:
                break
            if tag == 1:  # DT_NEEDED
                needed.append(_cstr(data, dstr + val))
    versions = {}
    vn = by_type.get(SHT_GNU_VERNEED)
    if vn is not None:
        vstr = sections[vn["link"]]["off"]
        off = vn["off"]
        for _ in range(vn["info"]):
            _, cnt, file_, aux, nxt = struct.unpack_from("<HHIII", data, off)
            lib = _cstr(data, vstr + file_)
            a = off + aux
            for _ in range(cnt):
                _, _, _, name, anext = struct.unpack_from("<IHHII", data, a)
                versions.setdefault(lib, set()).add(_cstr(data, vstr + name))
                a += anext
            if not nxt:
                break
            off += nxt
    return {"machine": ELF_MACHINES.get(e_machine, str(e_machine)), "type": e_type, "needed": needed,
            "exports": exports, "versions": versions}


# ---- PE (PE32+) ---------------------------------------------------------------------------------------------------
PE_MACHINES = {0x8664: "x86_64", 0xAA64: "aarch64"}


def read_pe(data):
    """{'machine', 'dll', 'imports', 'exports'}: imports are the DLL names of the import table."""
    if data[:2] != b"MZ":
        raise FormatError("not a PE file (no MZ header)")
    pe = struct.unpack_from("<I", data, 0x3C)[0]
    if data[pe:pe + 4] != b"PE\0\0":
        raise FormatError("not a PE file (no PE signature)")
    machine, n_sections, _, _, _, opt_size, characteristics = struct.unpack_from("<HHIIIHH", data, pe + 4)
    opt = pe + 24
    if struct.unpack_from("<H", data, opt)[0] != 0x20B:
        raise FormatError("not PE32+")
    n_dirs = struct.unpack_from("<I", data, opt + 108)[0]
    dirs = [struct.unpack_from("<II", data, opt + 112 + 8 * i) for i in range(n_dirs)]
    sec = []
    for i in range(n_sections):
        _, vsize, va, rawsize, rawptr = struct.unpack_from("<8sIIII", data, opt + opt_size + 40 * i)
        sec.append((va, max(vsize, rawsize), rawptr))

    def at(rva):
        for va, size, raw in sec:
            if va <= rva < va + size:
                return raw + rva - va
        raise FormatError("RVA 0x%x is in no section" % rva)

    exports = set()
    if n_dirs > 0 and dirs[0][0]:
        e = at(dirs[0][0])
        n_names, _, names_rva = struct.unpack_from("<III", data, e + 24)  # NumberOfNames, functions, names
        for i in range(n_names):
            exports.add(_cstr(data, at(struct.unpack_from("<I", data, at(names_rva) + 4 * i)[0])))
    imports = []
    if n_dirs > 1 and dirs[1][0]:
        d = at(dirs[1][0])
        while True:
            lookup, _, _, name, thunk = struct.unpack_from("<IIIII", data, d)
            if not (lookup or name or thunk):
                break
            imports.append(_cstr(data, at(name)))
            d += 20
    delayed = []
    if n_dirs > 13 and dirs[13][0]:
        d = at(dirs[13][0])
        while True:
            fields = struct.unpack_from("<8I", data, d)
            if not any(fields):
                break
            delayed.append(_cstr(data, at(fields[1])))
            d += 32
    return {"machine": PE_MACHINES.get(machine, hex(machine)), "dll": bool(characteristics & 0x2000),
            "imports": imports + delayed, "exports": exports}


# ---- Mach-O (64-bit, little-endian, thin) -------------------------------------------------------------------------
MACHO_CPUS = {0x01000007: "x86_64", 0x0100000C: "arm64"}
LC_SYMTAB, LC_DYSYMTAB, LC_CODE_SIGNATURE, LC_BUILD_VERSION, LC_VERSION_MIN_MACOSX = 0x2, 0xB, 0x1D, 0x32, 0x24
LC_DYLD_INFO, LC_DYLD_INFO_ONLY, LC_DYLD_EXPORTS_TRIE = 0x22, 0x80000022, 0x80000033
MH_DYLIB = 6
CS_ADHOC = 0x2


def _version(v):
    return (v >> 16, (v >> 8) & 0xFF, v & 0xFF)


def _uleb(data, off):
    value = shift = 0
    while True:
        b = data[off]
        off += 1
        value |= (b & 0x7F) << shift
        shift += 7
        if b < 0x80:
            return value, off


def _export_trie(data, start, size):
    """The names in a Mach-O export trie: what dyld resolves against, so what the library exports."""
    names, todo, seen = set(), [(0, "")], set()
    while todo:
        node, prefix = todo.pop()
        if node in seen or node >= size:
            raise FormatError("malformed export trie")
        seen.add(node)
        terminal, off = _uleb(data, start + node)
        if terminal:
            names.add(prefix)
        off += terminal
        n_children = data[off]
        off += 1
        for _ in range(n_children):
            end = data.index(b"\0", off)
            edge = data[off:end].decode("ascii", "replace")
            child, off = _uleb(data, end + 1)
            todo.append((child, prefix + edge))
    return names


def read_macho(data):
    """{'cpu', 'filetype', 'minos', 'exports', 'signature'}: minos is (major, minor, patch) for macOS; exports the
    names of the export trie (with Mach-O's leading underscore); signature is None or check_signature's dict."""
    magic, cputype, _, filetype, ncmds, _, _ = struct.unpack_from("<IIIIIII", data, 0)
    if magic != 0xFEEDFACF:
        raise FormatError("not a thin 64-bit little-endian Mach-O file")
    off = 32
    minos = None
    platform = None
    symtab = dysymtab = signature = trie = None
    for _ in range(ncmds):
        cmd, size = struct.unpack_from("<II", data, off)
        if cmd == LC_BUILD_VERSION:
            platform, minos_raw = struct.unpack_from("<II", data, off + 8)
            minos = _version(minos_raw)
        elif cmd == LC_VERSION_MIN_MACOSX:
            platform, minos = 1, _version(struct.unpack_from("<I", data, off + 8)[0])
        elif cmd == LC_SYMTAB:
            symtab = struct.unpack_from("<IIII", data, off + 8)
        elif cmd == LC_DYSYMTAB:
            dysymtab = struct.unpack_from("<18I", data, off + 8)
        elif cmd == LC_CODE_SIGNATURE:
            signature = struct.unpack_from("<II", data, off + 8)
        elif cmd in (LC_DYLD_INFO, LC_DYLD_INFO_ONLY):
            trie = struct.unpack_from("<II", data, off + 40)
        elif cmd == LC_DYLD_EXPORTS_TRIE:
            trie = struct.unpack_from("<II", data, off + 8)
        off += size
    if trie is None:
        raise FormatError("no export trie (LC_DYLD_INFO or LC_DYLD_EXPORTS_TRIE)")
    exports = _export_trie(data, trie[0], trie[1]) if trie[1] else set()
    sig = check_signature(data, *signature) if signature else None
    return {"cpu": MACHO_CPUS.get(cputype, hex(cputype)), "filetype": filetype, "platform": platform,
            "minos": minos, "exports": exports, "signature": sig}


def check_signature(data, dataoff, datasize):
    """Reads the embedded signature (a big-endian SuperBlob) and verifies its code directory: every page of the
    file before the signature hashed again and compared. Returns {'adhoc', 'hash', 'pages', 'bad_pages',
    'identifier', 'cms'}: cms is True when a signature by a certificate (a non-empty CMS blob) is present."""
    blob = data[dataoff:dataoff + datasize]
    magic, _, count = struct.unpack_from(">III", blob, 0)
    if magic != 0xFADE0CC0:
        raise FormatError("the code signature is not an embedded signature SuperBlob")
    cd = None
    cms = False
    for i in range(count):
        btype, boff = struct.unpack_from(">II", blob, 12 + 8 * i)
        bmagic, blen = struct.unpack_from(">II", blob, boff)
        if btype == 0 and bmagic == 0xFADE0C02:
            cd = boff
        elif bmagic == 0xFADE0B01 and blen > 8:
            cms = True
    if cd is None:
        raise FormatError("the code signature has no code directory")
    (_, _, _, flags, hash_off, ident_off, _, n_code, code_limit, hash_size, hash_type, _, page_log2) = \
        struct.unpack_from(">IIIIIIIIIBBBB", blob, cd)
    algos = {1: hashlib.sha1, 2: hashlib.sha256}
    if hash_type not in algos:
        raise FormatError("unknown code directory hash type %d" % hash_type)
    page = 1 << page_log2
    bad = []
    for i in range(n_code):
        chunk = data[i * page:min((i + 1) * page, code_limit)]
        want = blob[cd + hash_off + i * hash_size:cd + hash_off + (i + 1) * hash_size]
        if algos[hash_type](chunk).digest()[:hash_size] != want:
            bad.append(i)
    pages_needed = (code_limit + page - 1) // page
    if n_code != pages_needed:
        bad.append("count: %d slots for %d pages" % (n_code, pages_needed))
    return {"adhoc": bool(flags & CS_ADHOC), "hash": algos[hash_type]().name, "pages": n_code, "bad_pages": bad,
            "identifier": _cstr(blob, cd + ident_off), "cms": cms, "code_limit": code_limit, "dataoff": dataoff,
            "page_size": page}


def read(path):
    """The reader for whatever format the file is in, with 'format' added."""
    with open(path, "rb") as f:
        data = f.read()
    if data[:4] == b"\x7fELF":
        info, fmt = read_elf(data), "ELF"
    elif data[:2] == b"MZ":
        info, fmt = read_pe(data), "PE"
    elif data[:4] == b"\xcf\xfa\xed\xfe":
        info, fmt = read_macho(data), "Mach-O"
    else:
        raise FormatError("%s: not an ELF, PE or Mach-O file" % path)
    info["format"] = fmt
    return info
