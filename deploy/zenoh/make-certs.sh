#!/bin/sh
# Certificates for bench-tls.json5 and its clients, with the openssl CLI (EC P-256 keys).
#
#   make-certs.sh ca     DIR                 the lab CA: DIR/ca.pem (public), DIR/ca.key (secret)
#   make-certs.sh bench  DIR SAN [NAME]      the bench's server certificate, DIR/NAME.pem + .key
#                                            (NAME defaults to bench); SAN lists every name or
#                                            address clients connect to, e.g.
#                                            DNS:bench-1.lab,IP:10.0.0.5
#   make-certs.sh client DIR CN              a client certificate with common name CN,
#                                            DIR/CN.pem + .key; CN is what the bench's ACL
#                                            names in its "operators" subject
#
# Keys are written 0600, certificates 0644, and nothing existing is overwritten. ca.key signs every certificate:
# keep it off the benches and clients.
set -eu

die() { echo "make-certs.sh: $*" >&2; exit 2; }
[ $# -ge 2 ] || die "usage: make-certs.sh ca DIR | bench DIR SAN [NAME] | client DIR CN"
cmd=$1 dir=$2
mkdir -p "$dir"
umask 077

fresh() { for f in "$@"; do [ ! -e "$f" ] || die "$f exists; not overwritten"; done; }

leaf() { # name cn extendedKeyUsage [subjectAltName]
    [ -f "$dir/ca.pem" ] && [ -f "$dir/ca.key" ] || die "no CA in $dir: run 'make-certs.sh ca $dir' first"
    fresh "$dir/$1.pem" "$dir/$1.key"
    ext=$(mktemp)
    {
        echo "basicConstraints=critical,CA:FALSE"
        echo "keyUsage=critical,digitalSignature"
        echo "extendedKeyUsage=$3"
        if [ -n "${4:-}" ]; then echo "subjectAltName=$4"; fi
    } >"$ext"
    openssl req -new -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -subj "/CN=$2" \
        -keyout "$dir/$1.key" -out "$dir/$1.csr" 2>/dev/null
    openssl x509 -req -in "$dir/$1.csr" -CA "$dir/ca.pem" -CAkey "$dir/ca.key" \
        -CAcreateserial -days 825 -extfile "$ext" -out "$dir/$1.pem" 2>/dev/null
    rm -f "$ext" "$dir/$1.csr"
    chmod 644 "$dir/$1.pem"
    echo "$dir/$1.pem $dir/$1.key (CN=$2)"
}

case $cmd in
ca)
    fresh "$dir/ca.pem" "$dir/ca.key"
    openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days 3650 \
        -subj "/CN=losbench lab CA" -keyout "$dir/ca.key" -out "$dir/ca.pem" 2>/dev/null
    chmod 644 "$dir/ca.pem"
    echo "$dir/ca.pem $dir/ca.key"
    ;;
bench)
    [ $# -ge 3 ] || die "usage: make-certs.sh bench DIR SAN [NAME]"
    case ${4:-bench} in *[!A-Za-z0-9._-]*) die "NAME must be letters, digits, '.', '_' or '-': $4" ;; esac
    leaf "${4:-bench}" "${4:-bench}" serverAuth "$3"
    ;;
client)
    [ $# -eq 3 ] || die "usage: make-certs.sh client DIR CN"
    case $3 in *[!A-Za-z0-9._-]*|'') die "CN must be letters, digits, '.', '_' or '-': $3" ;; esac
    leaf "$3" "$3" clientAuth
    ;;
*)
    die "unknown command $cmd (ca, bench or client)"
    ;;
esac
