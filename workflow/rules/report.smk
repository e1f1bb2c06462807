# Stage 6: the figures of chapter 5, each with its caption for `snakemake --report`.


rule figure:
    input:
        data="results/{experiment}/data.h5",
        generated=generated_files,
        asf=skeleton_file,
    output:
        report(
            "results/{experiment}/figures/{figure}.png",
            caption="../report/figure.rst",
            category="Figures",
            subcategory="{experiment}",
            labels={"experiment": "{experiment}", "figure": "{figure}"},
        ),
    wildcard_constraints:
        figure=r"fig5_\d+",
    log:
        "results/logs/{experiment}/figure_{figure}.log",
    benchmark:
        "results/benchmarks/{experiment}/figure_{figure}.tsv"
    conda:
        "../envs/tdbn.yaml"
    shell:
        "python -m tdbn figures --data {input.data:q} --generated {input.generated:q} --asf {input.asf:q} "
        "--output $(dirname {output:q}) --only {wildcards.figure} > {log:q} 2>&1"
