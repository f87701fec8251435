# flexbeam — see README.md
PYTHON ?= python
export PYTHONHASHSEED := 0

.PHONY: derive check-derive test test-all bench bench-quick notebooks install demo

install:
	$(PYTHON) -m pip install -e '.[test]'

derive:            ## regenerate generated/ from derive/ (byte-stable)
	$(PYTHON) -m derive

check-derive:      ## fail with a diff if generated/ is stale
	$(PYTHON) -m derive --check

test:              ## default test run (CI): everything but the slow cases
	$(PYTHON) -m pytest -m "not slow" -n 2

test-all:          ## including the slow cases
	$(PYTHON) -m pytest -n 2

bench:             ## full benchmark, writes bench/REPORT.md and README's headlines (from bench/data)
	$(PYTHON) -m flexbeam.bench --full
	$(PYTHON) -m flexbeam.bench.headlines

bench-quick:       ## CI-sized benchmark (a few minutes), into bench/quick/ (git-ignored; never over bench/REPORT.md)
	$(PYTHON) -m flexbeam.bench --quick --out bench/quick

notebooks:         ## execute the notebooks (copies with outputs in notebooks/executed/)
	$(PYTHON) notebooks/execute.py

demo:              ## the main job: the paper's case 1 (transport) with Un, Sz and F, CSVs and a figure in out/
	flexbeam simulate transport --model Un --out out/transport_Un.csv
	flexbeam simulate transport --model Sz --out out/transport_Sz.csv
	flexbeam simulate transport --model F --out out/transport_F.csv
	flexbeam plot out/transport_Un.csv out/transport_Sz.csv out/transport_F.csv --out out/transport.png
