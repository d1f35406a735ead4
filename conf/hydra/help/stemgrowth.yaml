# The text of `stemgrowth run --help` (`python -m pipeline --help`), made from the experiment files
# and the schema's dataclasses by pipeline.config.help: nothing in it is written twice.
app_name: stemgrowth
header: ""
footer: ""
template: ${stemgrowth_help:}
