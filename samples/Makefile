# Bake the sample assets as a batch, in either of two styles:
#
# 1. a rule per asset (below): make runs `bakery bake` once per asset; one folder of maps per
#    asset, each written atomically, so a failing asset leaves the others whole; `make -k -j2`
#    keeps going past a failure and rebakes what is older than its inputs.
#      make -C samples            # assets, then out/NAME/{normal.png,height.exr,report.json,...}
#      make -C samples RES=2048 BAKERY="bakery --verbose"
# 2. one `bakery batch` call on the manifest batch.toml (the same assets and settings): each asset
#    one task on a Dask cluster (local, or --scheduler tcp://HOST:PORT for a farm), skipped when
#    its inputs and settings are unchanged, batch.batch.json with every asset's status.
#      make -C samples batch
#      make -C samples batch BATCH_FLAGS="--scheduler tcp://farm:8786"
BAKERY ?= bakery
PYTHON ?= python3
RES ?= 1024
OUT ?= out
ASSETS ?= assets
NAMES := sphere plane spot

all: $(NAMES:%=$(OUT)/%/report.json)

$(ASSETS)/.stamp: make_assets.py
	$(PYTHON) make_assets.py $(ASSETS)
	touch $@

# a low.obj beside the high is baked onto; without one, bakery makes the low
$(OUT)/%/report.json: $(ASSETS)/.stamp
	$(BAKERY) bake $(firstword $(wildcard $(ASSETS)/$*/high.*)) \
	  $(if $(wildcard $(ASSETS)/$*/low.obj),--low $(ASSETS)/$*/low.obj) \
	  -o $(OUT)/$* --res $(RES) --maps normal,height,bump --overwrite --quiet

# style 2: the manifest's paths are relative to it (assets/NAME, out/NAME)
BATCH_FLAGS ?= -j 2
batch: assets/.stamp
	$(BAKERY) batch batch.toml $(BATCH_FLAGS)

clean:
	rm -rf $(OUT) $(ASSETS) batch.batch.json

.PHONY: all batch clean
