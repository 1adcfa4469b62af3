"""J1939 / ISO 11783 decoding through the DBC (no bus).

Every frame here is built by hand from the published layouts (SAE J1939-71 SSI / SSI2 / CCVS1,
ISO 11783-7 WBSD / GBSD); expected values are worked out from the layout, not with the code
under test.
"""
import ast
import math
from pathlib import Path

import pytest

from rollover_monitor.can.decode import (
    COUNTER_NAMES, PGN_FRAME_ID_MASK, CanValue, J1939Decoder, default_dbc_path, load_database,
)
from rollover_monitor.can.encode import J1939Encoder
from rollover_monitor.can.errors import CanDecodeError, CanEncodeError

REPO = Path(__file__).resolve().parents[1]
DBC = REPO / 'config' / 'j1939_rollover.dbc'
DEG = math.pi / 180.0

PGN_SSI, PGN_SSI2, PGN_CCVS1, PGN_WBSD, PGN_GBSD = 0xF013, 0xF029, 0xFEF1, 0xFE48, 0xFE49


def j1939_id(pgn, sa, priority=3):
    """29-bit J1939 id of a PDU2 (broadcast) PGN: priority | PGN | source address."""
    return (priority << 26) | (pgn << 8) | sa


def le(value, nbytes):
    return int(value).to_bytes(nbytes, 'little')


def ssi2_bytes(pitch_raw, roll_raw, byte6=0x11, latency=0):
    """SSI2: pitch u24 at byte 0, roll u24 at byte 3, byte 6 = comp/FOM bits, byte 7 latency."""
    return le(pitch_raw, 3) + le(roll_raw, 3) + bytes([byte6, latency])


def ssi2_raw(deg):
    return round((deg + 250.0) * 32768)


def ssi_raw(deg):
    return round((deg + 64.0) / 0.002)


def ssi_bytes(pitch_raw, roll_raw, rate_raw, byte6=0b01_00_00_00, latency=0):
    """SSI: pitch, roll, pitch rate u16 at bytes 0, 2, 4; byte 6 FOMs (bits 0-1, 2-3, 4-5)."""
    return le(pitch_raw, 2) + le(roll_raw, 2) + le(rate_raw, 2) + bytes([byte6, latency])


def by_quantity(values):
    out = {}
    for v in values:
        assert v.quantity not in out
        out[v.quantity] = v
    return out


@pytest.fixture()
def dec():
    return J1939Decoder(DBC)


# -- the DBC ----------------------------------------------------------------------------------
def test_dbc_messages_and_any_source_address():
    db = load_database(DBC)
    ids = {m.name: m.frame_id for m in db.messages}
    assert ids == {'SSI': 0x0CF01380, 'SSI2': 0x0CF02980, 'CCVS1': 0x18FEF180,
                   'WBSD': 0x0CFE4880, 'GBSD': 0x0CFE4980}
    assert all(m.is_extended_frame and m.length == 8 for m in db.messages)
    for pgn, name in ((PGN_SSI, 'SSI'), (PGN_SSI2, 'SSI2'), (PGN_CCVS1, 'CCVS1'),
                      (PGN_WBSD, 'WBSD'), (PGN_GBSD, 'GBSD')):
        for sa in (0x00, 0x1C, 0x80, 0xFD):
            for prio in (0, 3, 6, 7):
                assert db.get_message_by_frame_id(j1939_id(pgn, sa, prio)).name == name
    assert PGN_FRAME_ID_MASK == 0x03FFFF00
    assert db.get_message_by_name('SSI2').get_signal_by_name('RollAngleExtRange').spn == 4977
    assert db.get_message_by_name('CCVS1').get_signal_by_name('WheelBasedVehicleSpeed').spn == 84


def test_default_dbc_path_is_the_config_file(tmp_path, monkeypatch):
    monkeypatch.delenv('ROLLOVER_MONITOR_DBC', raising=False)
    assert default_dbc_path().resolve() == DBC.resolve()
    assert J1939Decoder().dbc_path == str(default_dbc_path())
    copy = tmp_path / 'mine.dbc'
    copy.write_text(DBC.read_text())
    monkeypatch.setenv('ROLLOVER_MONITOR_DBC', str(copy))
    assert default_dbc_path() == copy
    monkeypatch.setenv('ROLLOVER_MONITOR_DBC', str(tmp_path / 'absent.dbc'))
    with pytest.raises(CanDecodeError, match='absent.dbc'):
        default_dbc_path()


def test_missing_or_incomplete_dbc_raises(tmp_path):
    with pytest.raises(CanDecodeError, match='not found'):
        J1939Decoder(tmp_path / 'nope.dbc')
    partial = tmp_path / 'partial.dbc'
    partial.write_text(
        'VERSION ""\n\nNS_ :\n\nBS_:\n\nBU_:\n\n'
        'BO_ 2566844800 CCVS1: 8 Vector__XXX\n'
        ' SG_ WheelBasedVehicleSpeed : 8|16@1+ (0.00390625,0) [0|250.996] "km/h" Vector__XXX\n')
    with pytest.raises(CanDecodeError, match='no message SSI'):
        J1939Decoder(partial)


def test_can_package_does_not_import_python_can():
    for path in (REPO / 'rollover_monitor' / 'can').glob('*.py'):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                assert all(a.name.split('.')[0] != 'can' for a in node.names), path
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                assert node.module.split('.')[0] != 'can', path


# -- SSI2 -------------------------------------------------------------------------------------
@pytest.mark.parametrize('sa,priority', [(0x1C, 3), (0x80, 3), (0x80, 6), (0x05, 7)])
def test_ssi2_roll_pitch_si_rep103(dec, sa, priority):
    # roll -5 deg (left side down), pitch +3 deg nose up (SAE J670) = -3 deg in REP-103
    assert ssi2_raw(-5.0) == 8028160 == 0x7A8000
    data = ssi2_bytes(ssi2_raw(3.0), ssi2_raw(-5.0))
    assert data == bytes.fromhex('00807e00807a1100')
    values = dec.decode(123_456_789, j1939_id(PGN_SSI2, sa, priority), data)
    v = by_quantity(values)
    assert set(v) == {'roll', 'pitch'}
    assert v['roll'].value == pytest.approx(-5.0 * DEG, abs=1e-9)
    assert v['pitch'].value == pytest.approx(-3.0 * DEG, abs=1e-9)
    for x in values:
        assert x == CanValue(123_456_789, x.quantity, x.value, 'SSI2', sa)
    assert dec.counters['decoded'] == 1 and dec.counters['values'] == 2


def test_ssi2_j1939_convention_keeps_j670_pitch():
    dec = J1939Decoder(DBC, convention='j1939')
    v = by_quantity(dec.decode(0, j1939_id(PGN_SSI2, 0x80), ssi2_bytes(ssi2_raw(3.0),
                                                                        ssi2_raw(-5.0))))
    assert v['pitch'].value == pytest.approx(3.0 * DEG, abs=1e-9)
    assert v['roll'].value == pytest.approx(-5.0 * DEG, abs=1e-9)
    with pytest.raises(ValueError):
        J1939Decoder(DBC, convention='ned')


def test_ssi2_resolution_and_extremes(dec):
    # raw 0 = -250 deg; raw 0xFAFFFF = largest valid = 0xFAFFFF/32768 - 250 deg
    data = ssi2_bytes(0, 0xFAFFFF)
    v = by_quantity(dec.decode(0, j1939_id(PGN_SSI2, 0x80), data))
    assert v['pitch'].value == pytest.approx(250.0 * DEG, abs=1e-12)   # -(-250) in REP-103
    assert v['roll'].value == pytest.approx((0xFAFFFF / 32768.0 - 250.0) * DEG, abs=1e-12)
    one_lsb = by_quantity(dec.decode(0, j1939_id(PGN_SSI2, 0x80),
                                     ssi2_bytes(ssi2_raw(0.0), ssi2_raw(0.0) + 1)))
    assert one_lsb['roll'].value == pytest.approx(DEG / 32768.0, rel=1e-9)


@pytest.mark.parametrize('roll_raw,counter', [
    (0xFFFFFF, 'not_available'), (0xFF0000, 'not_available'),
    (0xFE0000, 'error_flag'), (0xFEFFFF, 'error_flag'),
    (0xFB0000, 'out_of_range'), (0xFDFFFF, 'out_of_range'),
])
def test_ssi2_raw_top_range_is_missing(dec, roll_raw, counter):
    values = dec.decode(0, j1939_id(PGN_SSI2, 0x80), ssi2_bytes(ssi2_raw(2.0), roll_raw))
    assert [v.quantity for v in values] == ['pitch']
    assert dec.counters[counter] == 1
    assert sum(dec.counters[k] for k in ('not_available', 'error_flag', 'out_of_range')) == 1


@pytest.mark.parametrize('roll_fom,counter', [(2, 'error_flag'), (3, 'not_available')])
def test_ssi2_roll_fom_flag_makes_roll_missing(dec, roll_fom, counter):
    # byte 6: pitch comp 1 (bits 0-1), pitch FOM 0 (2-3), roll comp 1 (4-5), roll FOM (6-7)
    byte6 = 0b01 | (0 << 2) | (0b01 << 4) | (roll_fom << 6)
    values = dec.decode(0, j1939_id(PGN_SSI2, 0x80),
                        ssi2_bytes(ssi2_raw(1.0), ssi2_raw(4.0), byte6=byte6))
    assert [v.quantity for v in values] == ['pitch']
    assert dec.counters[counter] == 1


def test_ssi2_pitch_fom_error_and_degraded(dec):
    byte6 = 0b01 | (2 << 2) | (0b01 << 4) | (1 << 6)  # pitch FOM error, roll FOM degraded
    v = by_quantity(dec.decode(0, j1939_id(PGN_SSI2, 0x80),
                               ssi2_bytes(ssi2_raw(1.0), ssi2_raw(4.0), byte6=byte6)))
    assert set(v) == {'roll'}                        # degraded is still a measurement
    assert v['roll'].value == pytest.approx(4.0 * DEG, abs=1e-9)
    assert dec.counters['error_flag'] == 1


def test_ssi2_compensation_field_is_informational(dec):
    byte6 = 0b11 | (0 << 2) | (0b10 << 4) | (0 << 6)  # compensation n/a and error, FOM ok
    values = dec.decode(0, j1939_id(PGN_SSI2, 0x80),
                        ssi2_bytes(ssi2_raw(1.0), ssi2_raw(4.0), byte6=byte6))
    assert len(values) == 2


def test_ssi2_latency_subtraction():
    dec = J1939Decoder(DBC, subtract_latency=True)
    data = ssi2_bytes(ssi2_raw(1.0), ssi2_raw(4.0), latency=10)  # 10 * 0.5 ms = 5 ms
    assert {v.stamp_ns for v in dec.decode(1_000_000_000, j1939_id(PGN_SSI2, 0x80), data)} == {
        995_000_000}
    data = ssi2_bytes(ssi2_raw(1.0), ssi2_raw(4.0), latency=0xFF)  # not available: no shift
    assert {v.stamp_ns for v in dec.decode(1_000_000_000, j1939_id(PGN_SSI2, 0x80), data)} == {
        1_000_000_000}


# -- SSI --------------------------------------------------------------------------------------
def test_ssi_angles_and_pitch_rate(dec):
    # roll +10 deg, pitch -2 deg (J670, nose down), pitch rate +1.5 deg/s (J670, nose rising)
    assert ssi_raw(10.0) == 37000 and ssi_raw(-2.0) == 31000 and ssi_raw(1.5) == 32750
    data = ssi_bytes(31000, 37000, 32750)
    assert data == bytes.fromhex('18798890ee7f4000')
    v = by_quantity(dec.decode(5, j1939_id(PGN_SSI, 0x1C), data))
    assert v['roll'].value == pytest.approx(10.0 * DEG, abs=1e-9)
    assert v['pitch'].value == pytest.approx(2.0 * DEG, abs=1e-9)
    assert v['pitch_rate'].value == pytest.approx(-1.5 * DEG, abs=1e-9)
    assert {x.source for x in v.values()} == {'SSI'}
    assert {x.source_address for x in v.values()} == {0x1C}


def test_ssi_16bit_limits_and_foms(dec):
    # 0xFAFF = 64255 -> 64.51 deg valid; 0xFB00 (64256) and above are not measurements
    v = by_quantity(dec.decode(0, j1939_id(PGN_SSI, 0x80), ssi_bytes(0xFB00, 0xFAFF, 0xFFFF)))
    assert set(v) == {'roll'}
    assert v['roll'].value == pytest.approx(64.51 * DEG, abs=1e-9)
    assert dec.counters['out_of_range'] == 1 and dec.counters['not_available'] == 1
    # pitch rate FOM 3 (bits 4-5) and roll FOM 2 (bits 2-3): only pitch is left
    byte6 = 0 | (2 << 2) | (3 << 4)
    v = by_quantity(dec.decode(0, j1939_id(PGN_SSI, 0x80),
                               ssi_bytes(ssi_raw(1.0), ssi_raw(1.0), ssi_raw(1.0), byte6=byte6)))
    assert set(v) == {'pitch'}
    assert dec.counters['error_flag'] == 1 and dec.counters['not_available'] == 2


# -- speeds -----------------------------------------------------------------------------------
def test_ccvs1_wheel_speed(dec):
    # SPN 84 at start bit 8: 36 km/h = 36 * 256 = 0x2400 -> 10 m/s
    data = bytes([0xFF]) + le(36 * 256, 2) + bytes([0xFF] * 5)
    v = by_quantity(dec.decode(7, j1939_id(PGN_CCVS1, 0x00, 6), data))
    assert v['wheel_speed'].value == pytest.approx(10.0, abs=1e-12)
    assert v['wheel_speed'].source == 'CCVS1' and v['wheel_speed'].source_address == 0x00
    top = by_quantity(dec.decode(7, j1939_id(PGN_CCVS1, 0x00, 6),
                                 bytes([0xFF]) + le(0xFAFF, 2) + bytes(5)))
    assert top['wheel_speed'].value == pytest.approx(0xFAFF / 256.0 / 3.6, abs=1e-12)
    assert dec.decode(7, j1939_id(PGN_CCVS1, 0x00, 6), bytes([0xFF]) + le(0xFFFF, 2) +
                      bytes(5)) == []
    assert dec.decode(7, j1939_id(PGN_CCVS1, 0x00, 6), bytes([0xFF]) + le(0xFB00, 2) +
                      bytes(5)) == []
    assert dec.counters['not_available'] == 1 and dec.counters['out_of_range'] == 1


def speed_distance_bytes(speed_raw, distance_raw=0, byte7=0xF5):
    """WBSD/GBSD: u16 speed (mm/s) at byte 0, u32 distance (mm) at byte 2, direction byte 7."""
    return le(speed_raw, 2) + le(distance_raw, 4) + bytes([0xFF, byte7])


@pytest.mark.parametrize('pgn,quantity,source', [(PGN_WBSD, 'wheel_speed', 'WBSD'),
                                                 (PGN_GBSD, 'ground_speed', 'GBSD')])
def test_iso11783_speed_direction(dec, pgn, quantity, source):
    fid = j1939_id(pgn, 0xF0)
    forward = 0b1111_01_01   # direction 1 in bits 0-1 (key switch 'not off' in bits 2-3)
    reverse = 0b1111_01_00   # direction 0
    v = dec.decode(1, fid, speed_distance_bytes(1500, 12345, forward))
    assert [(x.quantity, x.source, x.source_address) for x in v] == [(quantity, source, 0xF0)]
    assert v[0].value == pytest.approx(1.5, abs=1e-12)
    v = dec.decode(2, fid, speed_distance_bytes(1500, 12345, reverse))
    assert v[0].value == pytest.approx(-1.5, abs=1e-12)
    # direction 3 (not available) and 2 (error): unsigned magnitude, counted
    for byte7 in (0xFF, 0b1111_01_10):
        v = dec.decode(3, fid, speed_distance_bytes(1500, 0, byte7))
        assert v[0].value == pytest.approx(1.5, abs=1e-12)
    assert dec.counters['direction_unknown'] == 2
    # 64255 mm/s is the largest valid raw value; above it is not valid
    assert dec.decode(4, fid, speed_distance_bytes(64255))[0].value == pytest.approx(64.255)
    assert dec.decode(4, fid, speed_distance_bytes(64256)) == []
    assert dec.decode(4, fid, speed_distance_bytes(0xFE00)) == []
    assert dec.decode(4, fid, speed_distance_bytes(0xFFFF)) == []
    assert (dec.counters['out_of_range'], dec.counters['error_flag'],
            dec.counters['not_available']) == (1, 1, 1)


# -- frames that are ignored ------------------------------------------------------------------
def test_short_dlc_unknown_and_standard_ids_are_counted(dec):
    good = ssi2_bytes(ssi2_raw(1.0), ssi2_raw(2.0))
    assert dec.decode(0, j1939_id(PGN_SSI2, 0x80), good[:5]) == []
    assert dec.decode(0, j1939_id(PGN_SSI2, 0x80), b'') == []
    assert dec.decode(0, j1939_id(PGN_WBSD, 0x80), speed_distance_bytes(100)[:7]) == []
    assert dec.decode(0, j1939_id(PGN_CCVS1, 0x80), bytes([0xFF, 0x00])) == []
    assert dec.counters['malformed'] == 4
    # CCVS1 needs only bytes 0-2 for SPN 84
    assert len(dec.decode(0, j1939_id(PGN_CCVS1, 0x80), bytes([0xFF]) + le(256, 2))) == 1
    # EEC1 (PGN 61444) is not in the DBC; 11-bit ids are never J1939
    assert dec.decode(0, j1939_id(0xF004, 0x00), bytes(8)) == []
    assert dec.decode(0, 0x0CF029, good, is_extended=False) == []
    assert dec.decode(0, j1939_id(PGN_SSI2, 0x80) & 0x7FF, good, is_extended=False) == []
    assert dec.counters['unknown_id'] == 1 and dec.counters['non_extended'] == 2
    # junk never raises
    assert dec.decode(0, 0x3FFFFFFF, good) == []
    assert dec.decode(0, -1, good) == []
    assert dec.decode(0, j1939_id(PGN_SSI2, 0x80), None) == []
    assert dec.decode(0, 'x', good) == []
    assert dec.counters['malformed'] == 8
    assert dec.counters['frames'] == 12
    assert set(dec.counters) == set(COUNTER_NAMES)


def test_ssi2_seven_bytes_is_malformed(dec):
    # the latency byte 7 is not needed, but the FOMs of byte 6 are: 6 bytes is too short
    good = ssi2_bytes(ssi2_raw(1.0), ssi2_raw(2.0))
    assert len(dec.decode(0, j1939_id(PGN_SSI2, 0x80), good[:7])) == 2
    assert dec.decode(0, j1939_id(PGN_SSI2, 0x80), good[:6]) == []
    assert dec.counters['malformed'] == 1


def test_longer_payload_uses_first_eight_bytes(dec):
    data = ssi2_bytes(ssi2_raw(1.0), ssi2_raw(2.0)) + bytes(4)
    assert len(dec.decode(0, j1939_id(PGN_SSI2, 0x80), bytearray(data))) == 2


# -- encoder ----------------------------------------------------------------------------------
def test_encoder_matches_hand_built_frames():
    enc = J1939Encoder(DBC)
    fid, data = enc.encode_ssi2(-5.0 * DEG, -3.0 * DEG, sa=0x1C)
    assert fid == 0x0CF0291C
    assert data == ssi2_bytes(ssi2_raw(3.0), ssi2_raw(-5.0), byte6=0x11, latency=0)
    fid, data = enc.encode_ssi(10.0 * DEG, 2.0 * DEG, -1.5 * DEG, sa=0x1C)
    assert fid == 0x0CF0131C
    assert data == ssi_bytes(31000, 37000, 32750, byte6=0b01_00_00_00)
    fid, data = enc.encode_ccvs1(10.0, sa=0x00)
    assert fid == 0x18FEF100
    assert data == bytes([0xFF]) + le(0x2400, 2) + bytes([0xFF] * 5)
    fid, data = enc.encode_wbsd(-1.5, 12.345)
    assert fid == 0x0CFE4880
    # byte 6 max time of tractor power n/a; byte 7: reverse, key not off, others n/a
    assert data == le(1500, 2) + le(12345, 4) + bytes([0xFF, 0b11_11_01_00])
    fid, data = enc.encode_gbsd(2.0, priority=6, sa=0x2A)
    assert fid == 0x18FE492A
    assert data == le(2000, 2) + le(0xFFFFFFFF, 4) + bytes([0xFF, 0b1111_11_01])
    fid, data = enc.encode_ssi2(None, 0.0)
    assert data[3:6] == b'\xff\xff\xff' and data[6] >> 6 == 3


def test_encoder_round_trip_and_range_checks():
    enc, dec = J1939Encoder(DBC), J1939Decoder(DBC)
    for roll_deg, pitch_deg in ((-90.0, 45.0), (0.0, 0.0), (33.3, -12.7), (179.9, -179.9)):
        v = by_quantity(dec.decode(0, *enc.encode_ssi2(roll_deg * DEG, pitch_deg * DEG)))
        assert v['roll'].value == pytest.approx(roll_deg * DEG, abs=DEG / 32768)
        assert v['pitch'].value == pytest.approx(pitch_deg * DEG, abs=DEG / 32768)
    for speed in (-3.2, 0.0, 7.25):
        v = dec.decode(0, *enc.encode_wbsd(speed))
        assert v[0].value == pytest.approx(speed, abs=0.0005)
    with pytest.raises(CanEncodeError):
        enc.encode_ssi(70.0 * DEG, 0.0)            # SSI range is +-64.51 deg
    with pytest.raises(CanEncodeError):
        enc.encode_wbsd(64.3)                      # above 64.255 m/s
    with pytest.raises(CanEncodeError):
        enc.encode_ssi2(float('nan'), 0.0)
    with pytest.raises(CanEncodeError):
        enc.encode_ccvs1(1.0, sa=0xFE)
    with pytest.raises(CanEncodeError):
        enc.encode('SSI2', {'Nope': 1})


def test_module_level_encoders():
    from rollover_monitor.can import encode as d
    fid, data = d.encode_ssi2(0.1, -0.2, sa=0x42)
    assert fid & 0xFF == 0x42 and (fid & PGN_FRAME_ID_MASK) >> 8 == PGN_SSI2 and len(data) == 8
    assert (d.encode_ccvs1(1.0)[0] >> 8) & 0x3FFFF == PGN_CCVS1
    assert (d.encode_wbsd(1.0)[0] >> 8) & 0x3FFFF == PGN_WBSD
    assert (d.encode_gbsd(1.0)[0] >> 8) & 0x3FFFF == PGN_GBSD
    assert (d.encode_ssi(0.0, 0.0)[0] >> 8) & 0x3FFFF == PGN_SSI
