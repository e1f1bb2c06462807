# BVH files of CMU clips made by other tools, for the experiments that learn from BVH
# (overlays/bvh.yaml). They are copies of CMU data: made here, never committed.


rule suite_bvh:
    input:
        asf=ancient(cmu_file("subjects/{subject}/{subject}.asf")),
        amc=ancient(cmu_file("subjects/{subject}/{subject}_{trial}.amc")),
    output:
        "results/bvh/{subject}_{trial}_tdbn.bvh",
    wildcard_constraints:
        subject=r"\d+",
        trial=r"\d+",
    log:
        "results/logs/bvh/{subject}_{trial}_tdbn.log",
    benchmark:
        "results/benchmarks/bvh/{subject}_{trial}_tdbn.tsv"
    conda:
        "../envs/tdbn.yaml"
    shell:
        # the clip at the AMC's own 120 fps: a BVH experiment steps it down as it does an AMC
        "python -m tdbn export {input.asf:q} {input.amc:q} --fps 120 --bvh {output:q} > {log:q} 2>&1"


rule blender_bvh:
    input:
        bvh="results/bvh/{subject}_{trial}_tdbn.bvh",
        script=workflow.source_path("../scripts/blender_bvh.py"),
    output:
        bvh="results/bvh/{subject}_{trial}_blender.bvh",
        provenance="results/bvh/{subject}_{trial}_blender.json",
    wildcard_constraints:
        subject=r"\d+",
        trial=r"\d+",
    log:
        "results/logs/bvh/{subject}_{trial}_blender.log",
    benchmark:
        "results/benchmarks/bvh/{subject}_{trial}_blender.tsv"
    shell:
        # Debian's `blender` package; its BVH importer and exporter (see the script)
        "blender --background --factory-startup --python-exit-code 1 --python {input.script:q} "
        "-- {input.bvh:q} {output.bvh:q} {output.provenance:q} > {log:q} 2>&1"


# Every output of the experiments that learn from BVH files (none in the default config):
# `snakemake bvh_experiments --configfile config.yaml overlays/bvh.yaml`.
BVH_EXPERIMENTS = [name for name in EXPERIMENTS if is_bvh(name)]


rule bvh_experiments:
    input:
        [f"results/{e}/figures/{f}.png" for e in BVH_EXPERIMENTS for f in figure_names(SECTIONS[e]["scenarios"])],
        expand("results/{experiment}/metrics", experiment=BVH_EXPERIMENTS),
        [f"results/{e}/{folder}/{s}.{suffix}" for e in BVH_EXPERIMENTS for s in SECTIONS[e]["scenarios"]
         for folder, suffix in (("animations", "gif"), ("export", "bvh"))],
