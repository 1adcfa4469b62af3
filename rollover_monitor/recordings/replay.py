"""Replay a recording through the monitor, as fast as possible, deterministically.

Inputs: a rosbag2 bag (``/imu/data`` and, usually, the decoded CAN topics ``/can/*``) and,
optionally, raw CAN frames (from a candump ``.log`` / ``.asc``, opened by the caller through
``rollover_monitor.canbus``) which are decoded here with ``J1939Decoder``. When CAN frames are
given they are the CAN source: ``/can/*`` topics of the bag are then passed through, not fed.

Order and time:

* The bag is read in its own order (receive time: what the live node saw). CAN-log frames
  are merged in by stamp; the merge key of a bag message is its receive time
  (``bag_events``).
* The monitor gets header stamps. A stamp not newer than the previous one of its topic is
  *out of order*: counted, the first examples reported, and still given to the monitor
  (which resets its filter on a backwards IMU stamp, as the live node would).
* The monitor clock ticks at the node's period (``schedule.tick_period_s``) of recording time, through gaps
  (up to ``MAX_TICK_GAP_S`` of ticks per gap, then the grid jumps and the jump is reported),
  so staleness is evaluated exactly as often whatever the replay speed.
* Outputs are published by ``OutputSchedule`` (the same rule as the node) and written to the
  output bag at their stamps; inputs keep their bag receive times.

Outputs in ``out_dir``: ``output_bag/`` (inputs, every output topic, passed-through topics;
topics of the recording that the monitor publishes itself are kept as ``/recorded/...``),
``report/*.png``, ``summary.json`` (byte-identical for identical inputs), ``summary.txt``,
``blackbox/`` (with ``blackbox=True``).

A damaged bag is replayed up to the damage; everything is written, the summary says
``"complete": false``, and :class:`DamagedRecordingError` is raised at the end (its
``result`` attribute holds the :class:`ReplayResult`).

Output side in a helper process (``recordings.output_process``): from
``WRITER_PROCESS_MIN_MESSAGES`` messages in the bag's index (``writer_process=None``; ``True`` /
``False`` force it), the output bag is written by a helper process, so that the writes of a
long recording (70,000 for the 250 s bag of ``bench/bench_replay.py``) run beside the monitor on
a second core. The replay makes the same write
calls either way (``self.writer.write``: a ``BagWriter`` in this process, or an
``OutputProcess`` that sends them in chunks to the helper's ``BagWriter``, which makes them in
the same order), so the output bag is byte-identical. After closing the bag the helper draws
the report (the same PNGs): it imports matplotlib while the replay runs and draws two of the
six figures (about half of the drawing) in a forked child (``output_process.FORKED_FIGURES``),
so this process never loads matplotlib and only waits at the end. The monitor, the series, the
black box and the summary stay in this process. Below the threshold (the test suite's small
bags) a process would cost more than it saves.

The helper also reads the bag (``read_in_helper``; not with a CAN log, which is merged here, nor
with the black box, which keeps the recording's bytes): it sends the events of
``bag_events.decoded_events`` without the messages' bytes, and ``_copy`` keeps a message in the
output bag by naming it (``OutputProcess.copy``); the helper writes the bytes it read. The events
are the same either way (decoded by ``bag_events.decode_input``), so are the writes, and the
reading stops at the same message (a ``DamagedRecordingError`` or a ``bag_events.ReadFailure``
travels as the events' end). The garbage collector runs less often while a replay runs
(``collector.fewer_collections``).

What a failure of the helper means: a message whose bag time no bag can store (a corrupt CAN-log
stamp) is refused in this process, before it is queued, by the check ``BagWriter.write`` makes
(``bag.bag_time``), so a corrupt input stops the replay at the same message with the same
``DamagedRecordingError`` and the same outputs either way. Whatever else the helper fails on is
the output itself, not damage in the recording (the bag cannot be created or written: permission,
a full disk, the directory removed; or the helper died): it is not "replayed up to there" but
raised as ``OutputProcessError`` (a ``BagWriteError``: one line and exit code 2 on the command
line) naming the cause, when this process next sends a chunk or at the end. The replay then
stops, writes no summary (as when an in-process writer cannot finish its bag) and the helper is
terminated and joined. (An in-process writer's I/O error in the middle of the loop is still
caught as corrupt data, as before.)
"""
from __future__ import annotations

import heapq
import math
import sys
import time
from array import array
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rollover_monitor import conversions, topics
from rollover_monitor.monitor import Monitor
from rollover_monitor.pipeline import Pipeline
from rollover_monitor.plots.report_files import report_paths
from rollover_monitor.recordings import bagmsg
from rollover_monitor.recordings.bag import BagReader, BagWriter, remove_bag
from rollover_monitor.recordings.bag_events import ReadFailure, bag_events, decoded_events
from rollover_monitor.recordings.blackbox import BlackBox
from rollover_monitor.recordings.collector import fewer_collections
from rollover_monitor.recordings.errors import DamagedRecordingError, MissingTopicError, RecordingError, TopicTypeError
from rollover_monitor.recordings.output_process import BagSource, OutputProcess, OutputProcessError
from rollover_monitor.recordings.schedule import tick_period_s
from rollover_monitor.recordings.summary import build_summary, write_summary
from rollover_monitor.settings import build_settings, defaults

MAX_TICK_GAP_S = 10.0
MAX_EXAMPLES = 5
INPUT_KINDS = conversions.TOPIC_KINDS       # the node's: imu, slope, wheel_speed, ground_speed
RECORDED_PREFIX = '/recorded'
_PROGRESS_EVERY = 500
#: from this many messages in the bag (its index), the output side runs in a helper process
#: (``writer_process=None``); below it, starting a process costs more than it saves
WRITER_PROCESS_MIN_MESSAGES = 20_000


@dataclass
class TopicCounts:
    msgtype: str
    source: str = 'bag'                  # 'bag' or 'can log'
    role: str = 'input'                  # 'input' or 'passed through'
    messages: int = 0
    processed: int = 0
    rejected: int = 0
    passed_through: int = 0
    out_of_order: int = 0
    reasons: dict = field(default_factory=dict)
    renamed_to: str | None = None
    last_stamp: int | None = None

    def reject(self, reason):
        self.rejected += 1
        self.reasons[reason] = self.reasons.get(reason, 0) + 1

    def as_dict(self):
        d = {'type': self.msgtype, 'source': self.source, 'role': self.role, 'messages': self.messages}
        if self.role == 'input':
            d.update(processed=self.processed, rejected=self.rejected,
                     rejected_reasons=dict(sorted(self.reasons.items())), out_of_order=self.out_of_order)
        else:
            d['passed_through'] = self.passed_through
            if self.renamed_to:
                d['written_as'] = self.renamed_to
        return d


class Series:
    """Time series of the published outputs (for the report plots and the summary), compact arrays.

    The stamps (``t_ns``) in an int64 array, exact; the other figures, one row per step, in one
    flat ``array('d')`` (one ``extend`` per step), as the step gives them: roll and pitch in
    radians, the tilt unsigned with its side. The columns (``series.t_ns``, ``series.roll_deg``,
    ...) are numpy arrays made from them when read: the angles in degrees (``np.degrees``, the same
    values as ``math.degrees``), the tilt signed (+ towards the right side) and NaN where it is not
    finite."""

    NAMES = ('t_ns', 'level', 'roll_deg', 'pitch_deg', 'tilt_deg', 'static_margin_deg', 'energy_margin_j',
             'time_to_rollover_s', 'rops_energy_j', 'rops_energy_ratio', 'speed_mps', 'max_speed_mps')
    # the stored row: level, roll (rad), pitch (rad), left (1.0: the tilt leans left), tilt (deg,
    # unsigned), then the other NAMES as they are
    _ROW = ('level', 'roll', 'pitch', 'left', 'tilt', 'static_margin_deg', 'energy_margin_j', 'time_to_rollover_s',
            'rops_energy_j', 'rops_energy_ratio', 'speed_mps', 'max_speed_mps')
    _COLUMN = {n: k for k, n in enumerate(_ROW)}

    def __init__(self):
        self._t = array('q')
        self._rows = array('d')
        self.can_t_ns, self.can_roll_deg = array('d'), array('d')
        self.acc_t_ns, self.acc_roll_deg = array('d'), array('d')

    def add(self, out):
        r, e = out.risk, out.estimate           # an estimate not initialised has NaN roll, pitch and speed
        self._t.append(out.stamp_ns)
        self._rows.extend((r.level, e.roll, e.pitch, r.side == 'left', r.tilt_deg, r.static_margin_deg,
                           r.energy_margin_j, r.time_to_rollover_s, r.expected_rops_energy_j, r.rops_energy_ratio,
                           e.speed, r.recommended_max_speed))

    def _column(self, name):
        return np.frombuffer(self._rows, dtype=float).reshape(-1, len(self._ROW))[:, self._COLUMN[name]].copy()

    def __getattr__(self, name):
        if name == 't_ns':
            return np.frombuffer(self._t, dtype=np.int64).copy()
        if name in ('roll_deg', 'pitch_deg'):
            return np.degrees(self._column(name[:-4]))
        if name == 'tilt_deg':
            tilt = self._column('tilt')
            tilt = np.where(self._column('left') != 0.0, -tilt, tilt)
            return np.where(np.isfinite(tilt), tilt, np.nan)
        if name in self._COLUMN and name not in ('roll', 'pitch', 'left', 'tilt'):
            return self._column(name)
        raise AttributeError(name)

    def as_dict(self) -> dict:
        """Every column by name (plain arrays, e.g. to send to another process)."""
        out = {n: getattr(self, n) for n in self.NAMES}
        out.update(can_t_ns=self.can_t_ns, can_roll_deg=self.can_roll_deg, acc_t_ns=self.acc_t_ns,
                   acc_roll_deg=self.acc_roll_deg)
        return out

    def __len__(self):
        return len(self._t)


@dataclass
class ReplayResult:
    out_dir: Path
    summary: dict
    text: str
    files: list
    wall_s: float
    messages: int
    error: RecordingError | None = None
    #: the helper process' figures when it wrote the output bag (``OutputProcess.finish``: records,
    #: ``cpu_s`` (the helper's own), ``write_s``, ``close_s``, ``report_s``, ``report`` and
    #: ``report_forked`` (the figures it drew, those its child drew), ``report_child_cpu_s``,
    #: ``wait_s`` = how long this process waited for it at the end, ``start_method``); None when
    #: the bag was written here. Wall-clock values: for benchmarks, never written to an output file.
    helper: dict | None = None

    @property
    def complete(self) -> bool:
        return self.error is None


class Replayer:
    """One replay run; use :func:`replay`."""

    def __init__(self, tractor, values=None, remap=None, storage='mcap', blackbox=False, dbc_path=None,
                 progress=False, names=None, writer_process: bool | None = None):
        self.tractor = tractor
        self.values = dict(defaults() if values is None else values)
        self.settings = build_settings(self.values)
        self.tick_ns = int(round(tick_period_s(self.settings.inputs) * 1e9))
        self.remap = dict(remap or {})
        self.storage = storage
        self.use_blackbox = blackbox
        self.dbc_path = dbc_path
        self.progress = progress
        self.names = dict(names or {})
        self.writer_process = writer_process

    # ------------------------------------------------------------ setup
    def _check_inputs(self, reader: BagReader, can_log: bool):
        present = {t.name: t.msgtype for t in reader.topics.values()}
        if topics.IMU not in present:
            hint = ''
            imus = [n for n, t in present.items() if t == topics.INPUT_TOPICS[topics.IMU]]
            if imus:
                hint = f'; an IMU topic is there: try --remap {imus[0]}={topics.IMU}'
            raise MissingTopicError(
                f'{reader.path}: no {topics.IMU} ({topics.INPUT_TOPICS[topics.IMU]}) in the recording; topics present: '
                f'{reader.describe_topics()}{hint}', path=reader.path, topic=topics.IMU, present=present)
        for name, kind in INPUT_KINDS.items():
            if name in present and present[name] != topics.INPUT_TOPICS[name] and not (can_log and kind != 'imu'):
                raise TopicTypeError(f'{reader.path}: topic {name} has type {present[name]}; the monitor reads '
                                     f'{topics.INPUT_TOPICS[name]} there', path=reader.path, topic=name)

    def _prepare_out(self, out_dir: Path):
        out_dir.mkdir(parents=True, exist_ok=True)
        remove_bag(out_dir / 'output_bag')
        report = out_dir / 'report'
        if report.is_dir():
            for p in report.glob('*.png'):
                p.unlink()
        bb = out_dir / 'blackbox'
        if bb.is_dir():
            for p in bb.glob('blackbox_*'):
                remove_bag(p)
        for name in ('summary.json', 'summary.txt'):
            if (out_dir / name).exists():
                (out_dir / name).unlink()

    # ------------------------------------------------------------ streams
    def _can_events(self, frames, decoder):
        seq = 0
        it = iter(frames)
        while True:
            try:
                frame = next(it, None)
            except Exception as exc:  # noqa: BLE001 - CanSourceError, OSError: the log, not the bag
                # The CAN log stops here and the bag goes on; reported as damage of the CAN log.
                self.can_error = f'{type(exc).__name__}: {exc}'
                return
            if frame is None:
                return
            stamp, arb, data, ext = frame[0], frame[1], frame[2], frame[3]
            self.can_frames += 1
            values = decoder.decode(stamp, arb, data, ext)
            if not values:
                continue
            for topic, msgtype, st, flds in conversions.can_value_messages(values, self.settings.base_frame):
                seq += 1
                yield (st, 1, seq, 'can', (topic, msgtype, st, flds, stamp), None)

    # ------------------------------------------------------------ main
    def run(self, bag_path, out_dir, can_frames=None, can_name=None) -> ReplayResult:
        with fewer_collections():
            return self._run_all(bag_path, out_dir, can_frames, can_name)

    def _run_all(self, bag_path, out_dir, can_frames, can_name) -> ReplayResult:
        wall0 = time.perf_counter()
        out_dir = Path(out_dir)
        reader = BagReader(bag_path, self.remap)
        can_log = can_frames is not None
        self._check_inputs(reader, can_log)
        decoder = None
        if can_log:
            # Built before the output directory is touched: a bad dbc_file stops here, one line.
            from rollover_monitor.can.decode import J1939Decoder
            decoder = J1939Decoder(self.dbc_path) if self.dbc_path else J1939Decoder()
        self._prepare_out(out_dir)

        self.monitor = Monitor(self.tractor, self.settings)
        self.pipeline = Pipeline(self.monitor, float(self.values.get('diagnostics.period_s', 1.0)))
        self.series = Series()
        self.counts: dict[str, TopicCounts] = {}        # bag topics
        self.can_counts: dict[str, TopicCounts] = {}    # topics decoded from the CAN log
        self.out_of_order_examples = []
        self.time_jumps = []
        self.can_frames = 0
        self.stamps_far = 0
        self.stamps_far_examples = []
        self.can_error = None
        self.can_log_counters = getattr(can_frames, 'counters', None)
        self.first_key = None
        self.last_key = None
        self.clock = None
        self.next_tick = None
        self.messages = 0
        use_helper = self.writer_process
        if use_helper is None:
            n = reader.message_count
            use_helper = n is not None and n >= WRITER_PROCESS_MIN_MESSAGES
        # The helper reads the bag too, unless a CAN log is merged in or the black box keeps
        # the recording's bytes here.
        self.use_helper = bool(use_helper)
        self.read_in_helper = bool(use_helper and not can_log and not self.use_blackbox)
        self.imu_bytes = reader.decodes_like_default(topics.INPUT_TOPICS[topics.IMU])    # the bag's own IMU type: rosbags
        source = BagSource(str(bag_path), self.remap, self.imu_bytes) if self.read_in_helper else None
        # before any thread of this run (black box, progress bar) starts: see output_process.start_method
        self.writer = (OutputProcess(out_dir / 'output_bag', self.storage, source=source) if use_helper
                       else BagWriter(out_dir / 'output_bag', self.storage))
        try:
            return self._run(reader, bag_path, out_dir, can_log, can_frames, can_name, decoder, wall0)
        finally:
            if use_helper:
                self.writer.shutdown()

    def _run(self, reader, bag_path, out_dir, can_log, can_frames, can_name, decoder, wall0):
        self.blackbox = None
        if self.use_blackbox:
            self.blackbox = BlackBox(float(self.values.get('blackbox.pre_s', 10.0)),
                                     float(self.values.get('blackbox.post_s', 5.0)), out_dir / 'blackbox',
                                     storage=self.storage)
        if self.read_in_helper:
            streams = [self.writer.events()]
        else:
            streams = [decoded_events(bag_events(reader.messages(), can_log, self.imu_bytes), reader.deserialize)]
        if can_log:
            streams.append(self._can_events(can_frames, decoder))
            for t in (topics.CAN_SLOPE, topics.CAN_WHEEL_SPEED, topics.CAN_GROUND_SPEED):
                self.can_counts[t] = TopicCounts(topics.INPUT_TOPICS[t], source='can log')
        for t in sorted(reader.topics.values(), key=lambda t: t.name):
            kind = INPUT_KINDS.get(t.name)
            if kind is not None and not (can_log and kind != 'imu'):
                self.counts[t.name] = TopicCounts(t.msgtype)
            else:
                tc = TopicCounts(t.msgtype, role='passed through')
                if t.name in topics.OUTPUT_TOPICS or t.name in topics.FORMER_OUTPUT_TOPICS or (can_log and t.name in INPUT_KINDS):
                    # Recorded outputs, and with --can the recorded /can/* topics, keep their data
                    # under /recorded/... so the output bag's own topics have one source each.
                    tc.renamed_to = RECORDED_PREFIX + t.name
                self.counts[t.name] = tc

        bar = None
        if self.progress:
            from tqdm import tqdm
            bar = tqdm(total=reader.message_count, unit='msg', file=sys.stderr, mininterval=0.5,
                       desc='replay', leave=False, dynamic_ncols=True)
        error = None
        pending = 0
        try:
            merged = heapq.merge(*streams) if len(streams) > 1 else streams[0]
            for key, _src, _seq, kind, item, extra in merged:
                self._advance(key)
                if kind == 'can':
                    self._can_input(*item)
                elif kind == 'bad_stamp':
                    self._bad_stamp_input(item, *extra)
                elif kind is None:
                    self._pass_through(item)
                else:
                    self._bag_input(kind, key, item, extra)
                self.messages += 1
                if bar is not None:
                    pending += 1
                    if pending >= _PROGRESS_EVERY:
                        bar.update(pending)
                        pending = 0
        except OutputProcessError:
            raise                    # the output cannot be written: not damage in the recording
        except DamagedRecordingError as exc:
            error = exc
        except Exception as exc:  # noqa: BLE001 - corrupt data inside an intact-looking chunk
            # rosbags does not check chunk CRCs: flipped bytes surface as garbage stamps or CDR
            # that the decoder or the writer cannot take. Stop there, as at any damage, and keep
            # everything done so far.
            error = DamagedRecordingError(
                f'{reader.path}: corrupt data after {self.messages} messages '
                f'({getattr(exc, "type_name", type(exc).__name__)}: {exc}); replayed up to there', path=reader.path,
                messages_read=self.messages)
        finally:
            if bar is not None:
                bar.update(pending)
                bar.close()
            reader.close()
        if error is None and self.can_error is not None:
            error = DamagedRecordingError(f'{can_name or "CAN log"}: cannot be read after {self.can_frames} frames '
                                          f'({self.can_error}); the bag was replayed to its end', path=can_name,
                                          messages_read=self.messages)
        self._final_tick()
        self.writer.close()          # with the helper: the rest is sent, the helper closes the bag meanwhile
        bb_paths = self.blackbox.flush() if self.blackbox else []

        report = dict(series=self.series, report_dir=out_dir / 'report', thresholds=self.settings.thresholds,
                      rops_rating=self.monitor.risk.rating, t0_ns=self.first_key,
                      title=f'{self.names.get("bag", Path(bag_path).name)}: {self.tractor.name}',
                      can=(self.series.can_t_ns, self.series.can_roll_deg),
                      accel=(self.series.acc_t_ns, self.series.acc_roll_deg))
        helper = None
        drawn_in_helper = isinstance(self.writer, OutputProcess)
        if drawn_in_helper:
            # The helper draws the report after closing the bag (matplotlib imported there
            # meanwhile; two of the six figures, half of the drawing, in a forked child); its
            # failure raises OutputProcessError at `finish`. The summary is built while it draws.
            self.writer.send_report(report)
            pngs = report_paths(report['report_dir'])
        else:
            from rollover_monitor.plots.recording import plot_report
            pngs = plot_report(**report)
        summary = build_summary(self, reader, bag_path, can_name, decoder, error, out_dir, bb_paths, pngs)
        if drawn_in_helper:
            helper = self.writer.finish()
        text = write_summary(summary, out_dir)
        wall = time.perf_counter() - wall0
        files = [out_dir / 'output_bag', *pngs, out_dir / 'summary.json', out_dir / 'summary.txt', *bb_paths]
        result = ReplayResult(out_dir, summary, text, files, wall, self.messages, error, helper)
        if error is not None:
            error.result = result
        return result

    # ------------------------------------------------------------ clock
    def _advance(self, key):
        if self.first_key is None:
            self.first_key = key
            self.next_tick = -(-key // self.tick_ns) * self.tick_ns
        if self.last_key is None or key > self.last_key:
            self.last_key = key
        if key <= self.next_tick:
            return
        limit = self.next_tick + int(MAX_TICK_GAP_S * 1e9)
        period = self.tick_ns
        while self.next_tick <= key and self.next_tick <= limit:
            self._tick(self.next_tick)
            self.next_tick += period
        if self.next_tick <= key:
            jump_to = (key // period) * period
            self.time_jumps.append((self.next_tick - period, jump_to))
            self.next_tick = jump_to
            self._tick(self.next_tick)
            self.next_tick += period

    def _final_tick(self):
        if self.next_tick is not None and self.last_key is not None:
            while self.next_tick <= self.last_key:
                self._tick(self.next_tick)
                self.next_tick += self.tick_ns

    def _tick(self, stamp):
        self._after(self.pipeline.tick(stamp))

    # ------------------------------------------------------------ outputs
    def _after(self, step):
        """Write what the pipeline says to publish (at the monitor clock: never before the
        input that caused it), feed the series and the black box."""
        out, msgs = step.out, step.messages
        if out.source == 'imu' or (msgs and msgs[0][0] == topics.STATE):
            # every IMU step (the summary's extremes do not depend on the output rate), and the
            # states a silent IMU leaves to the tick
            self.series.add(out)
        if msgs:
            bb = self.blackbox
            t = out.clock_ns      # logged at the arrival of the input that caused it (the header keeps the stamp)
            if bb is None and self.use_helper:
                wf = self.writer.write_fields      # the helper serialises them (the black box needs the bytes here)
                for topic, msgtype, _stamp, fields in msgs:
                    wf(topic, msgtype, t, fields)
                return
            w = self.writer.write
            ser = bagmsg.serialize
            for topic, msgtype, _stamp, fields in msgs:
                raw = ser(msgtype, fields)
                w(topic, msgtype, t, raw)
                if bb is not None:
                    bb.add(topic, msgtype, t, raw)
        if step.trigger is not None and self.blackbox is not None:
            self.blackbox.trigger(out.clock_ns, step.trigger)

    # ------------------------------------------------------------ inputs
    def _order(self, tc: TopicCounts, topic, stamp):
        if tc.last_stamp is not None and stamp <= tc.last_stamp:
            tc.out_of_order += 1
            if len(self.out_of_order_examples) < MAX_EXAMPLES:
                self.out_of_order_examples.append({'topic': topic, 'index': tc.messages, 'stamp_ns': stamp,
                                                   'previous_stamp_ns': tc.last_stamp,
                                                   'step_s': (stamp - tc.last_stamp) * 1e-9})
        else:
            tc.last_stamp = stamp

    def _feed_measurements(self, kind, meas, tc: TopicCounts, arrival_ns: int):
        """Feed the measurements of one CAN input message (slope: roll and pitch; a speed)."""
        pl = self.pipeline
        used, reasons = False, []
        for m in meas:
            step = pl.measurement(m, arrival_ns)
            out = step.out
            self._after(step)
            if out.accepted:
                used = True
            else:
                reasons.append(out.reason)
        if used:
            tc.processed += 1
        else:
            tc.reject('+'.join(sorted(set(reasons))) or 'rejected')
        if kind == 'slope' and math.isfinite(meas[0].value):
            self.series.can_t_ns.append(meas[0].stamp_ns)
            self.series.can_roll_deg.append(math.degrees(meas[0].value))

    def _feed_imu(self, sample, frame_id, tc: TopicCounts, arrival_ns: int):
        step = self.pipeline.imu(sample, arrival_ns, frame_id)
        out = step.out
        ok = out.accepted or out.reason == 'time_reset'
        self._after(step)
        if ok:
            tc.processed += 1
        else:
            tc.reject(out.reason)
        a = sample.accel
        series = self.series
        try:
            # the roll first: a reading without it leaves neither array longer than the other
            roll = math.degrees(math.atan2(float(a[1]), float(a[2])))
            series.acc_t_ns.append(sample.stamp_ns)
        except (TypeError, ValueError, IndexError):
            return
        series.acc_roll_deg.append(roll)

    def _copy(self, name, m, with_definition=False):
        """Keep a bag message in the output bag (and the black box, with its type's definition
        for a passed-through topic) under `name`."""
        if self.read_in_helper:
            self.writer.copy(name, m.msgtype, m.log_ns, m.topic)     # the helper read it and holds its bytes
            return
        self.writer.write(name, m.msgtype, m.log_ns, m.raw, m.info)
        if self.blackbox is not None:
            self.blackbox.add(name, m.msgtype, m.log_ns, m.raw, m.info.msgdef if with_definition else '')

    def _bag_input(self, kind, key, m, decoded_input):
        """An input message of the bag; `decoded_input`: ``(header stamp, decoded)``
        (``bag_events.decoded_events``)."""
        tc = self.counts[m.topic]
        self._copy(m.topic, m)
        stamp, decoded = decoded_input
        self._order(tc, m.topic, key if stamp is None else stamp)
        tc.messages += 1
        if decoded is None:
            tc.reject('undecodable')
            return
        tag = decoded[0]
        if tag == 'imu_fields':
            # an IMU message in the plain layout, read from its bytes (equal to rosbags' message; tested)
            sample, frame_id = bagmsg.imu_sample_of_fields(decoded[1])
            self._feed_imu(sample, frame_id, tc, key)
        elif tag == 'imu':
            self._feed_imu(decoded[1], decoded[2], tc, key)
        elif tag == 'values':
            self._feed_measurements(kind, decoded[1], tc, key)
        else:
            raise ReadFailure(decoded[1], decoded[2])

    def _bad_stamp_input(self, m, kind, problem, far_example):
        """An input with an unusable header stamp: kept in the output bag, counted, not fed."""
        if far_example is not None:
            self.stamps_far += 1
            if len(self.stamps_far_examples) < MAX_EXAMPLES:
                self.stamps_far_examples.append(far_example)
        tc = self.counts[m.topic]
        self._copy(m.topic, m)
        tc.messages += 1
        tc.reject(problem)

    def _can_input(self, topic, msgtype, stamp, fields, frame_stamp):
        tc = self.can_counts[topic]
        raw = bagmsg.serialize(msgtype, fields)
        self.writer.write(topic, msgtype, frame_stamp, raw)
        if self.blackbox is not None:
            self.blackbox.add(topic, msgtype, frame_stamp, raw)
        self._order(tc, topic, stamp)
        tc.messages += 1
        kind = INPUT_KINDS[topic]
        self._feed_measurements(kind, conversions.plain_measurements(kind, fields), tc, frame_stamp)

    def _pass_through(self, m):
        tc = self.counts[m.topic]
        self._copy(tc.renamed_to or m.topic, m, with_definition=True)
        tc.messages += 1
        tc.passed_through += 1


def replay(bag_path, out_dir, *, tractor, values=None, remap=None, can_frames=None, can_name=None, storage='mcap',
           blackbox=False, dbc_path=None, progress=False, names=None, raise_on_damage=True,
           writer_process: bool | None = None) -> ReplayResult:
    """Replay `bag_path` (+ optional CAN frames ``(stamp_ns, id, data, is_extended)``) into `out_dir`.

    `values`: flat parameter values (``settings.load_params_file`` / ``defaults()``); `remap`:
    {recorded topic: monitor topic}; `names`: labels for the summary (``{'bag': ..., 'params': ...,
    'tractor': ...}``), so that the summary does not depend on absolute paths. `writer_process`:
    write the output bag (and draw the report) in a helper process; None = from
    ``WRITER_PROCESS_MIN_MESSAGES`` messages in the bag. The outputs are the same either way.
    """
    r = Replayer(tractor, values, remap, storage, blackbox, dbc_path, progress, names, writer_process)
    result = r.run(bag_path, out_dir, can_frames, can_name)
    if result.error is not None and raise_on_damage:
        raise result.error
    return result
