# The commands README names. Everything runs inside .venv, created on first use.
PY      := .venv/bin/python
STAMP   := .venv/.installed
SEED    ?= 0

.PHONY: venv data run lab test bench handout clean

venv: $(STAMP)
$(STAMP): requirements.txt requirements-dev.txt pyproject.toml
	test -x $(PY) || python3 -m venv .venv
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r requirements.txt -r requirements-dev.txt
	$(PY) -m pip install --quiet --no-deps -e .
	touch $(STAMP)

data: venv
	.venv/bin/hw2 data all --seed $(SEED)

run: data
	$(PY) -m hw2lib.build --out build

lab: venv
	.venv/bin/jupyter lab notebooks/ --KernelManager.transport_encryption=auto

test: venv
	MPLBACKEND=Agg $(PY) -m pytest

bench: venv build/bench-cv4/.installed
	for b in benchmarks/bench_*.py; do echo "== $$b"; $(PY) $$b || exit 1; done

# OpenCV 4.x (HOGDescriptor, gone in OpenCV 5) for benchmarks/bench_hog.py only, kept out of .venv
build/bench-cv4/.installed: benchmarks/requirements-bench.txt
	$(PY) -m pip install --quiet --no-deps --target build/bench-cv4 -r benchmarks/requirements-bench.txt
	touch $@

handout: venv
	rm -rf build/handout
	.venv/bin/hw2 handout build/handout --key build/handout_key.json

clean:
	rm -rf build data/generated
