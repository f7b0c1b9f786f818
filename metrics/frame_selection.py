"""Frame selection: ``--frames 0-99,150`` and ``--shard i/n``."""

from __future__ import annotations

from monosf.metrics.errors import InputError


def parse_frame_spec(spec: str | None, frame_ids: list[str]) -> list[str]:
    """The ids of ``frame_ids`` (e.g. ``"000002"``) selected by ``spec`` (numbers and ranges, inclusive).

    ``None`` selects all. Numbers that name no available frame are an error listing them.
    """
    if spec is None:
        return list(frame_ids)
    by_number = {int(frame_id): frame_id for frame_id in frame_ids}
    wanted: list[int] = []
    for part in spec.split(","):
        part = part.strip()
        if not part:
            continue
        try:
            if "-" in part:
                lo, hi = (int(x) for x in part.split("-", 1))
                if hi < lo:
                    raise ValueError
                wanted.extend(range(lo, hi + 1))
            else:
                wanted.append(int(part))
        except ValueError:
            raise InputError(f"--frames {spec!r}: cannot read {part!r} (use e.g. 0-99,150)") from None
    missing = sorted({n for n in wanted if n not in by_number})
    if missing:
        shown = ", ".join(str(n) for n in missing[:10]) + (" ..." if len(missing) > 10 else "")
        raise InputError(f"--frames {spec!r}: {len(missing)} frame(s) not in the data: {shown}")
    return [by_number[n] for n in sorted(set(wanted))]


def parse_shard(spec: str | None) -> tuple[int, int] | None:
    """``"i/n"`` (1-based i) -> (i, n)."""
    if spec is None:
        return None
    try:
        i, n = (int(x) for x in spec.split("/"))
    except ValueError:
        raise InputError(f"--shard {spec!r}: expected i/n, e.g. 1/4") from None
    if not 1 <= i <= n:
        raise InputError(f"--shard {spec!r}: need 1 <= i <= n")
    return i, n


def shard_frames(frame_ids: list[str], shard: tuple[int, int] | None) -> list[str]:
    """Contiguous block ``i`` of ``n`` (so merged shards keep frame order)."""
    if shard is None:
        return list(frame_ids)
    i, n = shard
    count = len(frame_ids)
    return frame_ids[(i - 1) * count // n : i * count // n]
