# Bake the sample assets as a batch: one folder of maps per asset, each written atomically, so a
# failing asset leaves the others whole. `make -k -j2` keeps going past a failure.
#
#   make -C samples            # assets, then out/NAME/{normal.png,height.exr,report.json,...}
#   make -C samples RES=2048 BAKERY="bakery --verbose"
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

clean:
	rm -rf $(OUT) $(ASSETS)

.PHONY: all clean
