# Filling in missing joints (issue 14): each trained experiment of `fill_in` fills in the
# parts of another motion with every method, then tabulates the errors and draws the
# true-vs-filled figure (Taylor, Hinton and Roweis 2006).


rule fill_in:
    input:
        unpack(fill_motion),
        data="results/{experiment}/data.h5",
        rbm="results/{experiment}/rbm.h5",
        hidden="results/{experiment}/hidden.h5",
        crbm="results/{experiment}/crbm.h5",
    output:
        "results/{experiment}/fill/{part}/{method}.h5",
    wildcard_constraints:
        experiment=r"[A-Za-z][A-Za-z0-9_]*",
        method=r"[a-z_]+",
    params:
        settings=fill_settings,
    log:
        "results/logs/{experiment}/fill_in/{part}_{method}.log",
    benchmark:
        "results/benchmarks/{experiment}/fill_in/{part}_{method}.tsv"
    conda:
        "../envs/tdbn.yaml"
    shell:
        "python -m tdbn fill --model $(dirname {input.data:q}) --asf {input.asf:q} --amc {input.amc:q} "
        "--missing {wildcards.part:q} --method {wildcards.method} {params.settings} "
        "-o {output:q} > {log:q} 2>&1"


rule fill_in_table:
    input:
        data="results/{experiment}/data.h5",
        rbm="results/{experiment}/rbm.h5",
        hidden="results/{experiment}/hidden.h5",
        crbm="results/{experiment}/crbm.h5",
        filled=filled_files,
    output:
        table=report(
            "results/{experiment}/fill/metrics.csv",
            caption="../report/fill_metrics.rst",
            category="Fill-in",
            subcategory="{experiment}",
        ),
        figure=report(
            "results/{experiment}/fill/right_hip.png",
            caption="../report/fill_figure.rst",
            category="Fill-in",
            subcategory="{experiment}",
        ),
    wildcard_constraints:
        experiment=r"[A-Za-z][A-Za-z0-9_]*",
    log:
        "results/logs/{experiment}/fill_in_table.log",
    benchmark:
        "results/benchmarks/{experiment}/fill_in_table.tsv"
    conda:
        "../envs/tdbn.yaml"
    shell:
        "python -m tdbn fill-table --model $(dirname {input.data:q}) --filled {input.filled:q} "
        "--output {output.table:q} --figure {output.figure:q} --figure-bone rfemur > {log:q} 2>&1"
