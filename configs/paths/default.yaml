root_dir: ${oc.env:PROJECT_ROOT,.}
data_dir: ${paths.root_dir}/data
output_dir: ${hydra:runtime.output_dir}
