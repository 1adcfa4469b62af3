# Two commands do all setup on a fresh machine:
#   make demo   - replays the bundled demo recording and writes the report to out/demo
#   make test   - runs the test suite
# Each creates the virtual environment .venv (Python 3.11, packages from PyPI) when missing.
VENV ?= .venv
PYTHON ?= $(shell command -v python3.11 || command -v python3)
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export ROS_DOMAIN_ID ?= 57
export MPLBACKEND := Agg

.PHONY: demo test bench env warning-quality

$(VENV)/.installed: requirements.txt setup.py msgs/install_msgs.py msgs/rollover_monitor_msgs/msg/*.msg
	test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install -q --disable-pip-version-check -r requirements.txt
	# the interface package rollover_monitor_msgs (RolloverState): ament_cmake + rosidl, into .venv
	$(VENV)/bin/python msgs/install_msgs.py $(VENV)
	$(VENV)/bin/pip install -q --disable-pip-version-check --no-deps --no-build-isolation -e .
	# setup.cfg puts the executables in lib/rollover_monitor (where ros2 run looks); link them into bin.
	for f in $(VENV)/lib/rollover_monitor/*; do ln -sf "$$(realpath $$f)" $(VENV)/bin/; done
	# compile the numba kernels once (filter step, model step, risk figures, look-ahead) into their caches
	$(VENV)/bin/python -c "from rollover_monitor.estimation import imu_step; from rollover_monitor.risk import figures, predict_scan, risk_step; imu_step.warm_up(); figures.warm_up(); predict_scan.warm_up(); risk_step.warm_up()"
	touch $@

env: $(VENV)/.installed

demo: $(VENV)/.installed
	$(VENV)/bin/rollover-monitor replay bags/demo --out out/demo

test: $(VENV)/.installed
	$(VENV)/bin/python -m pytest -q test

bench: $(VENV)/.installed
	for b in bench/bench_*.py; do $(VENV)/bin/python $$b || exit 1; done

# Warning quality (README "Warning quality"): score the monitor and the baselines on the MuJoCo set.
warning-quality: $(VENV)/.installed
	$(VENV)/bin/rollover-monitor evaluate bags/scenarios --params config/warning_quality.yaml --out out/warning_quality
	cp out/warning_quality/lead_vs_false_alarms.png docs/img/warning_quality.png
