"""Personal data in rating exports: found by column name and by content, never written.

The study promised its raters confidentiality, so a cohort folder holds nothing that
identifies a person.  Two checks run over every file a cohort is added from:

* **by column name**, in the languages labs export in (English, French, German, Spanish,
  Italian, Dutch, Portuguese), after folding accents, case, separators and camel case
  (``IPAddress`` -> ``ip address``, ``E-Mail Address`` -> ``e mail address``): names,
  e-mail, phone, postal address, IP address, location and coordinates, birth date,
  Qualtrics' ``Recipient*`` and ``ResponseId``, crowd-sourcing worker ids (Prolific,
  MTurk);
* **by content**, in every data cell of every column: values that look like e-mail
  addresses, phone numbers, IPv4/IPv6 addresses, coordinate pairs, Prolific ids (24 hex
  digits) or MTurk worker ids.

A finding is reported by file, column and first data row, never by its value.  Rater ids
that are personal are replaced by :func:`pseudonyms` (``R001``, ``R002``, ... in order of
first appearance).
"""

from __future__ import annotations

import ipaddress
import re
import unicodedata
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from hlstudy.display import agree, counted

# kind -> (exact tokens, stems matched inside the joined name)
_NAME_RULES: dict[str, tuple[frozenset[str], tuple[str, ...]]] = {
    "e-mail": (frozenset({"email", "emails", "mail", "courriel", "correo", "mailadresse"}),
               ("email", "courriel", "correoelectronico")),
    "phone": (frozenset({"phone", "telephone", "tel", "telefon", "telefono", "telefone", "telefoon", "mobile",
                         "mobil", "mobiel", "movil", "cell", "cellphone", "celular", "cellulare", "telemovel",
                         "handy", "portable", "fax", "whatsapp", "gsm"}),
              ("phone", "telefon", "telefoon", "telephon", "handynummer", "mobilnummer", "cellphone", "natel",
               "celular", "cellulare", "telemovel")),
    "IP address": (frozenset({"ip", "ipv4", "ipv6", "ipaddr"}), ("ipaddress", "ipaddr")),
    "postal address": (frozenset({"address", "addresse", "adresse", "adress", "adres", "addr", "street",
                                  "strasse", "straat", "rue", "calle", "rua", "postcode", "postal", "zip",
                                  "zipcode", "plz", "wohnort", "woonplaats", "domicile", "direccion", "indirizzo",
                                  "endereco", "morada", "anschrift", "cep"}),
                       ("address", "adresse", "strasse", "postcode", "postalcode", "zipcode", "postleitzahl",
                        "wohnort", "woonplaats", "codepostal", "direccion", "indirizzo", "endereco",
                        "anschrift", "codigopostal")),
    "location": (frozenset({"latitude", "longitude", "lat", "lon", "lng", "gps", "geo", "geolocation",
                            "location", "coordinates", "coords"}),
                 ("latitude", "longitude", "geolocation", "location", "coordinate")),
    "birth date": (frozenset({"dob", "birth", "born", "birthday", "birthdate", "birthplace", "naissance",
                              "geburt", "geburtsdatum", "geburtstag", "nacimiento", "nascita", "nascimento",
                              "geboren", "geboortedatum", "geboorte"}),
                   ("birth", "geburt", "naissance", "nacimiento", "nascita", "nascimento", "geboorte",
                    "dateofborn")),
    "name": (frozenset({"name", "names", "nom", "noms", "nome", "naam", "nombre", "nombres", "surname",
                        "forename", "vorname", "nachname", "prenom", "prenoms", "apellido", "apellidos",
                        "cognome", "familienname", "fullname", "firstname", "lastname", "givenname",
                        "familyname", "middlename", "username", "nickname", "initials", "voornaam",
                        "achternaam", "roepnaam", "tussenvoegsel", "sobrenome", "apelido"}),
             ("firstname", "lastname", "fullname", "surname", "givenname", "familyname", "middlename",
              "vorname", "nachname", "prenom", "apellido", "cognome", "forename", "username", "nickname",
              "voornaam", "achternaam", "sobrenome", "nomecompleto", "nombrecompleto")),
    "survey recipient": (frozenset({"recipient"}), ("recipient",)),
    "response id": (frozenset({"responseid"}), ("responseid", "recordid")),
    "platform id": (frozenset({"prolific", "mturk", "workerid", "worker"}),
                    ("prolific", "workerid", "mturk", "assignmentid", "turkid", "sonaid", "cloudresearch",
                     "externalreference", "externaldatareference")),
    "national id": (frozenset({"ssn", "passport"}), ("socialsecurity", "passport", "nationalid")),
}
# Words that make "name" (and only "name") describe a thing, not a person: expName,
# stimulus_name, file name, ...
_THING_WORDS = frozenset({
    "stim", "stimulus", "stimuli", "file", "filename", "image", "img", "video", "movie", "clip", "sound",
    "audio", "condition", "cond", "item", "character", "char", "letter", "glyph", "trial", "block", "exp",
    "experiment", "task", "loop", "routine", "component", "question", "survey", "font", "column", "field",
    "sheet", "project", "study", "lab", "site", "var", "variable", "key", "dataset", "session", "version",
    "device", "browser", "os", "platform", "screen", "host", "computer", "machine", "app", "software",
    "group", "team", "robot", "model", "feature", "label", "plugin", "node", "page", "form", "list",
})
_NAME_KINDS = frozenset({"name"})


def fold_column_name(column: str) -> tuple[list[str], str]:
    """A column name as lower-case ASCII tokens and the tokens joined.

    Camel case is split (``IPAddress`` -> ``ip``, ``address``), accents dropped
    (``Prénom`` -> ``prenom``), ``ß`` folded to ``ss``.

    >>> fold_column_name("LocationLatitude")
    (['location', 'latitude'], 'locationlatitude')
    >>> fold_column_name("E-Mail Address")[1]
    'emailaddress'
    """
    text = re.sub(r"(?<=[a-z0-9])(?=[A-Z])|(?<=[A-Z])(?=[A-Z][a-z])", " ", str(column))
    text = unicodedata.normalize("NFKD", text.casefold())
    text = "".join(ch for ch in text if not unicodedata.combining(ch))
    tokens = [t for t in re.split(r"[^a-z0-9]+", text) if t]
    return tokens, "".join(tokens)


def personal_kind_of_name(column: str) -> str | None:
    """The kind of personal data a column's name suggests, or None.

    >>> personal_kind_of_name("IPAddress"), personal_kind_of_name("Prénom"), personal_kind_of_name("expName")
    ('IP address', 'name', None)
    >>> personal_kind_of_name("Handynummer"), personal_kind_of_name("value")
    ('phone', None)
    """
    tokens, joined = fold_column_name(column)
    token_set = set(tokens)
    for kind, (exact, stems) in _NAME_RULES.items():
        if kind in _NAME_KINDS and token_set & _THING_WORDS:
            continue
        if token_set & exact or any(stem in joined for stem in stems):
            return kind
    return None


# ---------------------------------------------------------------- content
_DIGIT_OR_AT = re.compile(r"[\d@]")
_EMAIL = re.compile(r"[A-Za-z0-9._%+'-]+@[A-Za-z0-9-]+(?:\.[A-Za-z0-9-]+)*\.[A-Za-z]{2,}")
# An address with its @ written another way: "ann at example.org", "ann [at] example [dot] org"
# (anywhere), and ann.smith_example.org (in ids and file names: what the package's own
# experiment makes of an id with an @ when it names the participant's file).
_DOT = r"(?:\.|\s*[\[(]\s*dot\s*[\])]\s*)"
_TLD = r"(?:com|org|net|edu|gov|info|[a-z]{2})\b"
_EMAIL_AT = re.compile(r"[A-Za-z0-9._%+-]+\s*[\[(]?\s*\bat\b\s*[\])]?\s*[A-Za-z0-9-]{2,}(?:" + _DOT
                       + r"[A-Za-z0-9-]+)*" + _DOT + _TLD, re.I)
_EMAIL_UNDERSCORE = re.compile(r"[A-Za-z0-9.%+-]+_[A-Za-z0-9-]{2,}(?:\.[A-Za-z0-9-]+)*\." + _TLD, re.I)
_PHONE_CANDIDATE = re.compile(r"(?<![\w.,:])(?:\+|00)?\d[\d \t().\-/]{6,}\d(?![\w.,:])")
_DATE = re.compile(r"^\d{4}[-/.]\d{1,2}[-/.]\d{1,2}|^\d{1,2}[-/.]\d{1,2}[-/.]\d{2,4}(?!\d)")
_NODE_ID = re.compile(r"^\d+\.\d+(?:-\d+\.\d+)+$")  # jsPsych's internal_node_id
_IPV4 = re.compile(r"(?<![\d.])(?:\d{1,3}\.){3}\d{1,3}(?![\d.])")
_IPV6 = re.compile(r"(?<![\w:])(?:[0-9A-Fa-f]{0,4}:){2,7}[0-9A-Fa-f]{0,4}(?![\w:])")
_COORDINATES = re.compile(r"(?<![\d.])[-+]?\d{1,2}\.\d{4,}\s*[,;]\s*[-+]?\d{1,3}\.\d{4,}(?![\d.])")
_PROLIFIC = re.compile(r"^[0-9a-f]{24}$")
_MTURK = re.compile(r"^A(?=(?:[A-Z]*\d){2})(?=(?:\d*[A-Z]){2})[0-9A-Z]{11,20}$")


def _looks_like_phone(candidate: str) -> bool:
    text = candidate.strip()
    digits = sum(ch.isdigit() for ch in text)
    if not 8 <= digits <= 15 or _DATE.match(text) or _NODE_ID.match(text):
        return False
    if re.fullmatch(r"\d+[.,]\d+", text):
        return False  # a decimal number, however many digits
    international = text.startswith(("+", "00"))
    groups = [g for g in re.split(r"[ \t().\-/]+", text.lstrip("+")) if g]
    if len(groups) == 1:
        return international or (text.startswith("0") and 9 <= digits <= 11)
    return sum(len(g) >= 2 for g in groups) >= 2 and max(len(g) for g in groups) <= 8


def _is_ip(candidate: str) -> bool:
    try:
        address = ipaddress.ip_address(candidate)
    except ValueError:
        return False
    if address.version == 6:
        # Times such as 10:02:11 never parse, but require a hex letter or :: so that
        # nothing numeric slips through by accident.
        return "::" in candidate or any(ch.isalpha() for ch in candidate)
    return True


def personal_kind_of_value(value: str) -> str | None:
    """The kind of personal data a cell's text looks like, or None.

    >>> [personal_kind_of_value(v) for v in ("ann@example.org", "+33 6 12 34 56 78", "192.0.2.7",
    ...                                      "0.8125", "2025-03-01 10:02:11", "5f1e2d3c4b5a697887766554")]
    ['e-mail', 'phone', 'IP address', None, None, 'platform id']
    """
    text = str(value).strip()
    if len(text) < 7:
        return None
    if ("@" in text and _EMAIL.search(text)) or _EMAIL_AT.search(text):
        return "e-mail"
    if _PROLIFIC.match(text) or _MTURK.match(text):
        return "platform id"
    for match in _IPV4.finditer(text):
        if _is_ip(match.group()):
            return "IP address"
    if text.count(":") >= 2:
        for match in _IPV6.finditer(text):
            if _is_ip(match.group()):
                return "IP address"
    if _COORDINATES.search(text):
        return "location"
    for match in _PHONE_CANDIDATE.finditer(text):
        if _looks_like_phone(match.group()):
            return "phone"
    return None


# Given names common in the languages labs export in: a rater id or a file name holding one
# beside another capitalised word (John_Smith, "Maria Garcia") names a person.
GIVEN_NAMES = frozenset("""
aaron adam adrian agnes ahmed aisha alain alba albert alejandro alessandro alex alexander alexandra alice alicia
amelia ana andre andrea andreas andrew angela anna anne antoine antonio arthur aurelie barbara beatriz ben benjamin
bernard bruno camille carla carlos carmen caroline catherine charles charlotte chen chiara chris christian christine
claire clara claudia daniel daniela david diana diego dimitri dirk elena elisa elisabeth elizabeth ella emily emma
eric erik eva fabian fatima federico felix fernando francesca francesco francisco frank franz frederic gabriel
gabriela george georg giovanni giulia giuseppe hannah hans harry helen helena henri henrik hugo ines isabel
isabella jack jacob jakob james jan jana jane javier jean jennifer jessica joao johan johanna john jonas jorge
jose joseph juan julia julian julie karin katharina kevin klaus laura lea lena leon lisa lorenzo louis louise
luca lucas lucia luis luisa lukas maarten manuel marc marco margaret maria marie marina mario mark marta martin
mary mathieu matteo matthias max maximilian michael michel miguel mohamed mohammed monica nadia natalia nicolas
niels nina noah olivia oscar pablo paola patricia paul paula pedro peter philippe pierre pieter rafael raphael
rebecca ricardo richard robert roberto rosa ruth sam samuel sara sarah sebastian sergio simon sofia sophie stefan
stefano stephanie susan thomas tim tobias tom ursula valentina vincent wei william wolfgang xavier yusuf zoe
""".split())
_SUFFIX = re.compile(r"\.(csv|tsv|txt|json|xlsx|xls|ods|psydat|log)$", re.I)  # a data file's, not the name's
_PERSON = re.compile(r"^[A-ZÀ-Ý][a-zà-ÿ'’]+(?:[ _.-]+[A-ZÀ-Ý][a-zà-ÿ'’]+){1,3}$")


def _has_given_name(pieces: list[str]) -> bool:
    """True if a capitalised given name stands beside another capitalised word."""
    for k, piece in enumerate(pieces):
        if fold_column_name(piece)[1] in GIVEN_NAMES and piece[:1].isupper():
            near = pieces[max(0, k - 1):k] + pieces[k + 1:k + 2]
            if any(p[:1].isupper() and p.isalpha() for p in near):
                return True
    return False


def personal_kind_of_id(value: str) -> str | None:
    """The kind of personal data an identifier (a rater id, a file or folder name) looks like:
    what :func:`personal_kind_of_value` finds, an e-mail with its ``@`` written ``_``, or a
    person's name (``First Last``).

    >>> [personal_kind_of_id(v) for v in ("John Smith", "ann.smith_example.org", "P07", "lab-b_07", "Zoë-3")]
    ['name', 'e-mail', None, None, None]
    """
    text = str(value).strip()
    kind = personal_kind_of_value(text)
    if kind is not None:
        return kind
    if _EMAIL_UNDERSCORE.search(text):
        return "e-mail"
    if _PERSON.match(text) or _has_given_name([p for p in re.split(r"[\s_.\-]+", text) if p]):
        return "name"
    return None


def scan_ids(file: str, label: str, values: Iterable[str]) -> list[Finding]:
    """A finding for identifiers (rater ids) that look like personal data.

    >>> [f.describe() for f in scan_ids("export.csv", "rater", ["P1", "Maria Garcia", "John Smith"])]
    ["export.csv: column 'rater' (2 values that look like name, first at row 2)"]
    """
    kinds = [personal_kind_of_id(v) for v in values]
    hits = [(k, i) for i, k in enumerate(kinds) if k is not None]
    if not hits:
        return []
    return [Finding(file, label, hits[0][0], "content", hits[0][1] + 1, len(hits))]


def scan_file_name(name: str, label: str = "file name") -> list[Finding]:
    """Findings for a file or folder name that holds personal data (checked whole and piece by
    piece, the suffix left out); reported by ``label``, never by the name itself.

    >>> [f.kind for f in scan_file_name("ratings_ann.smith@example.org.csv")]
    ['e-mail']
    >>> [f.kind for f in scan_file_name("John_Smith_+44 117 496 0123.csv")], scan_file_name("Ratings_Final.csv")
    (['name', 'phone'], [])
    """
    stem = _SUFFIX.sub("", str(name))
    pieces = [p for p in re.split(r"[\s_\-]+", stem) if p]
    # Not the First-Last rule of ids: "Ratings_Final" is a file's name, not a person's.
    kinds = {personal_kind_of_value(stem), "e-mail" if _EMAIL_UNDERSCORE.search(stem) else None}
    kinds |= {personal_kind_of_value(p) for p in pieces}
    # A phone number split by the name's separators starts with + or 00 (a date never does).
    kinds |= {personal_kind_of_value(" ".join(pieces[i:j])) for i in range(len(pieces)) if pieces[i][:1] == "+"
              or pieces[i][:2] == "00" for j in range(i + 2, min(len(pieces), i + 6) + 1)}
    if _has_given_name(pieces):
        kinds.add("name")
    return [Finding(label, label, kind, "content", None, 1) for kind in sorted(kinds - {None})]


def redact_name(name: str, mapping: dict[str, str] | None = None) -> str:
    """A file or folder name safe to record: each personal id in ``mapping`` (also as the
    package's experiment writes it in a file name, with ``@`` and other signs as ``_``)
    replaced by its pseudonym, and anything still personal replaced by ``[removed]``.

    >>> redact_name("hlstudy-rating_ann.smith_example.org.csv", {"ann.smith@example.org": "R001"})
    'hlstudy-rating_R001.csv'
    >>> redact_name("John_Smith_+44 117 496 0123.csv")
    '[removed].csv'
    """
    for original in sorted(mapping or {}, key=len, reverse=True):
        if original:
            for written in dict.fromkeys((str(original), re.sub(r"[^A-Za-z0-9._-]", "_", str(original)))):
                name = name.replace(written, mapping[original])
    if not scan_file_name(name):
        return name
    suffix = _SUFFIX.search(name)
    return "[removed]" + (suffix.group() if suffix else "")


def source_redactor(names: list[str], mapping: dict[str, str] | None = None):
    """One redaction for every text a cohort writes or prints about its sources: a function
    that replaces, in a string or in every string of a dict / list (provenance, summary
    lines, warnings), each of ``names`` (file and folder names) by :func:`redact_name`'s form,
    wherever it appears (``"P-5f3e2a.csv row 1: slider_min"``).

    >>> redact = source_redactor(["hlstudy-rating_ann_example.org.csv"], {"ann@example.org": "R001"})
    >>> redact({"slider_range": "as the export records (hlstudy-rating_ann_example.org.csv row 1)"})
    {'slider_range': 'as the export records (hlstudy-rating_R001.csv row 1)'}
    """
    replacements = {}
    for name in dict.fromkeys(names):
        redacted = redact_name(name, mapping)
        if redacted != name:
            replacements[name] = redacted
            stem, safe = Path(name).stem, Path(redacted).stem
            if stem and stem != safe:
                replacements.setdefault(stem, safe)
    ordered = sorted(replacements, key=len, reverse=True)  # a file's name before its stem

    def redact(value):
        if isinstance(value, str):
            for original in ordered:
                value = value.replace(original, replacements[original])
            return value
        if isinstance(value, dict):
            return {key: redact(item) for key, item in value.items()}
        if isinstance(value, list | tuple):
            return type(value)(redact(item) for item in value)
        return value

    return redact


@dataclass(frozen=True)
class Finding:
    """Personal data found in a source: where (never what)."""

    file: str
    column: str
    kind: str
    by: str            # "name" (the column's name) or "content" (cell values)
    row: int | None = None
    count: int = 0

    def describe(self) -> str:
        """``export.csv: column 'Email' (e-mail, by its name)`` (a personal file name shown as
        ``[removed]``)."""
        file = redact_name(self.file)
        if self.by == "name":
            return f"{file}: column {self.column!r} ({self.kind}, by its name)"
        where = f", first at row {self.row}" if self.row is not None else ""
        return (f"{file}: column {self.column!r} ({counted(self.count, 'value')} that "
                f"{agree(self.count, 'looks', 'look')} like {self.kind}{where})")


def scan_column_names(file: str, columns: Iterable[str]) -> list[Finding]:
    """Findings for columns whose names look like personal data."""
    found = []
    for column in columns:
        kind = personal_kind_of_name(column)
        if kind is not None:
            found.append(Finding(file, str(column), kind, "name"))
    return found


def scan_values(file: str, column: str, values: pd.Series, rows: np.ndarray | None = None) -> list[Finding]:
    """A finding for a column whose cells look like personal data (the first kind seen).

    ``rows`` are the data-row numbers of ``values`` (default 1..n).
    """
    texts = values.astype(str)
    # Each distinct text once (an export repeats a participant's id on every row of theirs), and
    # a cheap filter first: personal values are at least 7 characters and hold a digit or @.
    kinds = {text: kind for text in pd.unique(texts) if len(text) >= 7 and _DIGIT_OR_AT.search(text)
             and (kind := personal_kind_of_value(text)) is not None}
    if not kinds:
        return []
    hit = texts.isin(list(kinds)).to_numpy()
    position = int(np.flatnonzero(hit)[0])
    row = int(rows[position]) if rows is not None else position + 1
    return [Finding(file, str(column), kinds[texts.iloc[position]], "content", row, int(hit.sum()))]


def scan_text(label: str, text: str) -> list[Finding]:
    """Findings for a free text such as ``--notes`` (checked piece by piece)."""
    pieces = re.split(r"[\s;,]+(?=\S)", str(text)) + [str(text)]
    kinds = {personal_kind_of_value(p) for p in pieces} - {None}
    return [Finding(label, label, kind, "content", None, 1) for kind in sorted(kinds)]


def redact_argument(word: str) -> str:
    """A command-line argument safe to record: e-mail addresses, phone numbers and IP addresses
    removed, and each part of a path that names a person replaced (:func:`redact_name`).

    >>> redact_argument("--out=/data/ann.smith@example.org/figures"), redact_argument("lab-b")
    ('--out=/data/[removed]/figures', 'lab-b')
    """
    word = redact_text(word)
    if "/" in word or "\\" in word:
        word = "/".join(redact_name(part) if part else part for part in word.split("/"))
    return word


def redact_text(text: str) -> str:
    """``text`` with e-mail addresses, phone numbers and IP addresses replaced by ``[removed]``.

    >>> redact_text("contact ann@example.org or +44 117 496 0123")
    'contact [removed] or [removed]'
    """
    text = _EMAIL.sub("[removed]", str(text))
    text = _IPV4.sub(lambda m: "[removed]" if _is_ip(m.group()) else m.group(), text)
    text = _COORDINATES.sub("[removed]", text)
    return _PHONE_CANDIDATE.sub(lambda m: "[removed]" if _looks_like_phone(m.group()) else m.group(), text)


def pseudonyms(ids: Iterable[str]) -> dict[str, str]:
    """Stable pseudonyms ``R001``, ``R002``, ... in order of first appearance.

    >>> pseudonyms(["b@x.org", "a@x.org", "b@x.org"])
    {'b@x.org': 'R001', 'a@x.org': 'R002'}
    """
    order = list(dict.fromkeys(str(i) for i in ids))
    width = max(3, len(str(len(order))))
    return {original: f"R{k + 1:0{width}d}" for k, original in enumerate(order)}
