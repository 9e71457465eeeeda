displacement d() { P += ÿ "Ã©" @ $ ` ~ \
; }
