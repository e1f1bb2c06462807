# Stage 5: motion people can look at and use elsewhere: GIF animations, AMC and BVH exports.


rule animate:
    input:
        generated="results/{experiment}/generated/{scenario}.h5",
        data="results/{experiment}/data.h5",
        asf=skeleton_file,
    output:
        report(
            "results/{experiment}/animations/{scenario}.gif",
            caption="../report/animation.rst",
            category="Animations",
            subcategory="{experiment}",
        ),
    params:
        # the section's clips and fps (the root pose): data.h5's settings; the motion is the input
        settings=settings_of("data.h5"),
        section=stage_section_json,
        root=CMU_ROOT,
    priority: 2
    log:
        "results/logs/{experiment}/animate_{scenario}.log",
    benchmark:
        "results/benchmarks/{experiment}/animate_{scenario}.tsv"
    conda:
        "../envs/tdbn.yaml"
    shell:
        "python -m tdbn animate --generated {input.generated:q} --data {input.data:q} --asf {input.asf:q} "
        "--section {params.section:q} --root {params.root:q} --output {output:q} > {log:q} 2>&1"


rule export_motion:
    input:
        generated="results/{experiment}/generated/{scenario}.h5",
        data="results/{experiment}/data.h5",
        asf=skeleton_file,
    output:
        amc="results/{experiment}/export/{scenario}.amc",
        asf="results/{experiment}/export/{scenario}.asf",
        bvh="results/{experiment}/export/{scenario}.bvh",
    params:
        # the section's clips and fps (the root pose): data.h5's settings; the motion is the input
        settings=settings_of("data.h5"),
        section=stage_section_json,
        root=CMU_ROOT,
    log:
        "results/logs/{experiment}/export_{scenario}.log",
    benchmark:
        "results/benchmarks/{experiment}/export_{scenario}.tsv"
    conda:
        "../envs/tdbn.yaml"
    shell:
        "python -m tdbn export --generated {input.generated:q} --data {input.data:q} --asf {input.asf:q} "
        "--section {params.section:q} --root {params.root:q} --amc {output.amc:q} --bvh {output.bvh:q} "
        "> {log:q} 2>&1"
