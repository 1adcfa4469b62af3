"""Property-based (hypothesis) tests of the CAN side: no exception escapes, and every frame and
every log line is counted exactly once (input = decoded + rejected)."""
import math
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rollover_monitor import conversions
from rollover_monitor.can.decode import J1939Decoder
from rollover_monitor.can.encode import encode_ssi2, encode_wbsd
from rollover_monitor.canbus import read_log

DECODER = J1939Decoder()
REJECTED = ('non_extended', 'unknown_id', 'malformed')
LINE_PARTS = ('frames', 'error_frames', 'remote_frames', 'bad_lines', 'bad_timestamps', 'timestamp_outliers',
              'other_lines')
KNOWN_IDS = [encode_ssi2(0.1, 0.0)[0], encode_wbsd(1.0)[0], 0x0CF01380, 0x18FEF100, 0x0CFE4980]
FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])

frames = st.tuples(
    st.integers(min_value=-(1 << 62), max_value=1 << 62),                                  # stamp
    st.one_of(st.sampled_from(KNOWN_IDS),                                                 # J1939 PGNs we read
              st.builds(lambda i, sa: (i & ~0xFF) | sa, st.sampled_from(KNOWN_IDS), st.integers(0, 255)),
              st.integers(min_value=-5, max_value=(1 << 32))),                             # any id, invalid too
    st.binary(max_size=70),
    st.booleans())


@FUZZ
@given(st.lists(frames, max_size=40))
def test_every_frame_is_decoded_or_rejected_and_values_are_finite(batch):
    DECODER.reset_counters()
    for stamp, arb, data, ext in batch:
        values = DECODER.decode(stamp, arb, data, ext)
        for v in values:
            assert math.isfinite(v.value)
        for item in conversions.can_value_messages(values):      # what the node and replay publish
            assert item[0].startswith('/can/')
    c = DECODER.counters
    assert c['frames'] == len(batch) == c['decoded'] + sum(c[k] for k in REJECTED)


def _candump(stamp_ns, arb, data, ext):
    sec, ns = divmod(abs(stamp_ns) % (1 << 62), 1_000_000_000)
    ident = f'{arb & 0x1FFFFFFF:08X}' if ext else f'{arb & 0x7FF:03X}'
    return f'({sec}.{ns // 1000:06d}) can0 {ident}#{data.hex().upper()}'


lines = st.one_of(
    st.builds(_candump, st.integers(0, 10**18), st.integers(0, 1 << 29), st.binary(max_size=8), st.booleans()),
    st.text(alphabet=st.characters(codec='utf-8', exclude_characters='\n\r'), max_size=80),
    st.sampled_from(['', '(1.5) can0', '(-3.000000) can0 123#00', '(1e400) can0 123#00', '(nan) vcan0 1#',
                     '(17.0) can0 20000080#0000000000000000', '(17.0) can0 123#R', '(17.0) can0 123##1AABB',
                     '   0.001 1 CF02980x Rx d 8 00 01 02 03 04 05 06 07', '#comment', '\x00\xff']))


def _write(tmp, name, body: bytes) -> Path:
    path = Path(tmp) / name
    path.write_bytes(body)
    return path


def _check(path, n_lines):
    got = read_log(path)
    frames_out = list(got)                     # never raises on content
    c = got.counters
    assert c['lines'] == n_lines == sum(c[k] for k in LINE_PARTS), c
    assert c['frames'] == len(frames_out)
    for f in frames_out:
        assert f.stamp_ns >= 0 and len(f.data) <= 64
        assert 0 <= f.arbitration_id <= (0x1FFFFFFF if f.is_extended else 0x7FF)
    return frames_out


@FUZZ
@given(st.lists(lines, max_size=40))
def test_every_candump_line_is_counted_once(log_lines):
    body = ''.join(line + '\n' for line in log_lines).encode('utf-8', 'surrogatepass')
    with tempfile.TemporaryDirectory() as tmp:
        _check(_write(tmp, 'fuzz.log', body), len(log_lines))


@FUZZ
@given(st.lists(lines, max_size=40), st.binary(max_size=200))
def test_every_asc_line_is_counted_once(log_lines, tail):
    header = ['date Wed May 14 10:00:00.050 2025', 'base hex  timestamps absolute', 'internal events logged',
              'Begin Triggerblock Wed May 14 10:00:00.050 2025']
    body = ''.join(line + '\n' for line in header + log_lines).encode('utf-8', 'surrogatepass')
    body += tail.replace(b'\n', b' ').replace(b'\r', b' ') + b'\n'
    with tempfile.TemporaryDirectory() as tmp:
        _check(_write(tmp, 'fuzz.asc', body), len(header) + len(log_lines) + 1)


@FUZZ
@given(st.lists(st.tuples(st.integers(0, 10**18), st.integers(0, 0x1FFFFFFF), st.binary(max_size=8),
                          st.booleans()), min_size=1, max_size=30))
def test_written_logs_read_back_frame_for_frame(batch):
    """Frames written by the project (microsecond stamps) read back exactly, in both formats,
    unless a stamp is an isolated jump of more than an hour (then it is counted as an outlier)."""
    from rollover_monitor.canbus import CanFrame, write_log
    frames_in = sorted(CanFrame(s // 1000 * 1000, a if e else a & 0x7FF, d, e) for s, a, d, e in batch)
    with tempfile.TemporaryDirectory() as tmp:
        for suffix in ('log', 'asc'):
            path = Path(tmp) / f'x.{suffix}'
            write_log(path, frames_in)
            got = read_log(path)
            out = list(got)
            assert len(out) + got.counters['timestamp_outliers'] == len(frames_in)
            if not got.counters['timestamp_outliers']:
                assert out == frames_in
