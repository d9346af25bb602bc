from bumptool.cli import main

main()
