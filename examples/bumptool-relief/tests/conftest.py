pytest_plugins = ["bumptool.testing"]  # bumptool_context, bumptool_plugin
