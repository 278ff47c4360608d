"""What every pifuzz Parquet file shares: a typed header in the file metadata, atomic writes, one-line errors.

Metadata keys (UTF-8): ``pifuzz.kind`` (``pair-pool``, ``bug-multiset``,
``oracle-results``, ``test-log``), ``pifuzz.schema_version``, and for
domain-bound files ``pifuzz.domain`` (the name), ``pifuzz.domain_options`` (JSON) and, for a plugin domain,
``pifuzz.domain_import`` (the ``MODULE:CLASS`` or ``path/to/file.py:CLASS`` that named it). Reading a file never
imports the plugin it records (``domains.recorded_class``).
"""

from __future__ import annotations

import json
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from pifuzz_rllib.core import domains
from pifuzz_rllib.core.domains.base import Domain
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.io.atomic import atomic_path

META = "pifuzz."
READ_ERRORS = (pa.ArrowException, OSError)


def header(kind: str, version: int, domain: Domain | None = None, **extra: str) -> dict[bytes, bytes]:
    """File metadata for a file of ``kind``, schema ``version`` (and ``domain``)."""
    meta = {"kind": kind, "schema_version": str(version), **extra}
    if domain is not None:
        meta.update(domain=domain.name, domain_options=json.dumps(domain.options(), sort_keys=True))
        spec = domains.import_spec(domain)
        if spec is not None:
            meta.update(domain_import=spec)
    return {(META + k).encode(): v.encode() for k, v in meta.items()}


def write_parquet(path: str | Path, table: pa.Table) -> None:
    """Write ``table`` to ``path`` atomically: a reader never sees half a file."""
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)


def unreadable(path: Path, e: Exception) -> PifuzzError:
    detail = " ".join(str(e).split())  # Arrow messages can span lines
    return PifuzzError(f"{path}: not a readable Parquet file (truncated or corrupt?): {detail}")


def pifuzz_metadata(schema: pa.Schema) -> dict[str, str]:
    """The ``pifuzz.*`` keys of a schema's metadata, without the prefix."""
    raw = schema.metadata or {}
    return {k.decode()[len(META) :]: v.decode() for k, v in raw.items() if k.startswith(META.encode())}


def read_header(path: str | Path, kind: str, version: int | tuple[int, ...]) -> dict[str, str]:
    """The pifuzz metadata of ``path``, checked to be of ``kind`` and schema ``version`` (or one of them)."""
    path = Path(path)
    try:
        schema = pq.read_schema(path)
    except FileNotFoundError:
        raise PifuzzError(f"{path}: {kind} file not found") from None
    except READ_ERRORS as e:
        raise unreadable(path, e) from None
    meta = pifuzz_metadata(schema)
    if meta.get("kind") != kind:
        raise PifuzzError(f"{path}: not a {kind} file (pifuzz.kind is {meta.get('kind')!r})")
    versions = (version,) if isinstance(version, int) else version
    if meta.get("schema_version") not in map(str, versions):
        raise PifuzzError(
            f"{path}: {kind} schema version {meta.get('schema_version')}; this pifuzz reads version "
            f"{' or '.join(map(str, versions))}"
        )
    return meta


def header_options(path: Path, meta: dict[str, str]) -> dict:
    """The domain options recorded in a header."""
    try:
        return json.loads(meta.get("domain_options", ""))
    except json.JSONDecodeError:
        raise PifuzzError(f"{path}: pifuzz.domain_options is not valid JSON") from None


def file_domain(path: Path, meta: dict[str, str]) -> Domain:
    """The domain a file's header names, built with the options it records."""
    cls = domains.recorded_class(str(meta.get("domain")), meta.get("domain_import"), f"{path}: {meta.get('kind')}")
    return domains.build(cls, header_options(path, meta), f"{path}: domain {cls.name!r}")


def file_kind(path: str | Path) -> str | None:
    """The ``pifuzz.kind`` of a Parquet file's header (None if it has none)."""
    path = Path(path)
    try:
        return pifuzz_metadata(pq.read_schema(path)).get("kind")
    except FileNotFoundError:
        raise PifuzzError(f"{path}: file not found") from None
    except READ_ERRORS as e:
        raise unreadable(path, e) from None


def _canonical(options: dict) -> dict:
    return json.loads(json.dumps(options, sort_keys=True))


def check_domain(path: Path, meta: dict[str, str], domain: Domain) -> None:
    """Refuse a file of another domain, or of the same domain with other options.

    An option the header does not record (one added to the domain after the
    file was written) counts as the option's default.
    """
    options = header_options(path, meta)
    recorded = {**type(domain)().options(), **options}  # the defaults, overridden by what the header records
    runtime = set(type(domain).runtime_options)  # how it is simulated, not what it is
    same = _canonical({k: v for k, v in recorded.items() if k not in runtime}) == _canonical(
        {k: v for k, v in domain.options().items() if k not in runtime}
    )
    if meta.get("domain") != domain.name or not same:
        raise PifuzzError(
            f"{path}: {meta['kind']} of domain {meta.get('domain')!r} with options {options}, "
            f"not {domain.name!r} with options {domain.options()}"
        )


def with_new_fields(column: pa.ChunkedArray, expected: pa.DataType) -> pa.ChunkedArray:
    """A struct ``column`` written before nullable fields were added to its type, given them as nulls; any other
    column as it is."""
    have = column.type
    if not (pa.types.is_struct(have) and pa.types.is_struct(expected)) or have == expected:
        return column
    old = {f.name: f for f in have}
    if set(old) - set(expected.names) or any(
        old.get(f.name, f).type != f.type or (f.name not in old and not f.nullable) for f in expected
    ):
        return column
    chunks = [
        pa.StructArray.from_arrays(
            [c.field(f.name) if f.name in old else pa.nulls(len(c), f.type) for f in expected],
            fields=list(expected),
            mask=c.is_null() if c.null_count else None,
        )
        for c in column.chunks
    ]
    return pa.chunked_array(chunks, type=expected)


def read_parquet(path: str | Path, schema: pa.Schema | None) -> pa.Table:
    """The table at ``path``, whose columns must be exactly ``schema``'s (if given; a record column written before
    nullable fields were added to its type reads with them null, ``with_new_fields``)."""
    path = Path(path)
    try:
        table = pq.read_table(path)
    except READ_ERRORS as e:
        raise unreadable(path, e) from None
    if schema is not None and table.schema.names == schema.names:
        columns = [with_new_fields(table.column(f.name), f.type) for f in schema]
        fields = [field.with_type(c.type) for field, c in zip(table.schema, columns)]
        table = pa.Table.from_arrays(columns, schema=pa.schema(fields, metadata=table.schema.metadata))
    if schema is not None and not table.schema.remove_metadata().equals(schema):
        kind = pifuzz_metadata(table.schema).get("kind", "pifuzz")
        raise PifuzzError(f"{path}: columns do not match the {kind} schema")
    return table
