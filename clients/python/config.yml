# openapi-python-client's settings for the Python client of api.yaml (docs/api.md):
#   openapi-python-client generate --path api.yaml --config clients/python/config.yml --meta none
# Binary downloads (figures, archives, backups) are read as bytes, as application/octet-stream is.
project_name_override: waddington-client
package_name_override: waddington_client
content_type_overrides:
  image/svg+xml: application/octet-stream
  application/gzip: application/octet-stream
  application/vnd.sqlite3: application/octet-stream
# The generated code is left as generated (no formatter run after it).
post_hooks: []
